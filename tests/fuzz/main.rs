//! Every parser we wrote, fed mutated copies of valid files (ours): OBJ and
//! its MTL, GLB, scene files (JSON and TOML), `split.json`, `transforms.json`,
//! images and drawings, and fit checkpoints. A case passes when the parser
//! returns, within the harness's rules (no panic, no hang, bounded memory),
//! either a value or an error that names the file it read.
//!
//! `SVRF_FUZZ_CASES` sets the cases per target (2,000 by default; the
//! longer runs of `scripts/fuzz.sh` take more). Every input that ever broke
//! a rule lives in `tests/fuzz/regressions/<target>/` and runs first.

mod corpus;
mod harness;
mod mutate;
mod seeds;

use proptest::test_runner::{Config, RngAlgorithm, TestCaseError, TestRng, TestRunner};
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// A parser under test: reads the file at the path, `Err` with its message.
type Parse = fn(&Path) -> Result<(), String>;

fn cases() -> u32 {
    std::env::var("SVRF_FUZZ_CASES").ok().and_then(|v| v.parse().ok()).unwrap_or(2000)
}

/// A target: the file it mutates, the files an error may name (the file,
/// or the one that reads it), and the parser.
struct Target {
    name: &'static str,
    file: &'static str,
    named: &'static [&'static str],
    parse: Parse,
}

/// Runs one input through the target's parser under the harness's rules.
fn run_one(dir: &Path, t: &Target, bytes: Vec<u8>) -> Result<(), String> {
    let path = dir.join(t.file);
    std::fs::write(&path, &bytes).map_err(|e| format!("{}: {e}", path.display()))?;
    let (named, parse) = (t.named, t.parse);
    harness::run_case(bytes.len(), harness::CASE_TIME, move || {
        if let Err(msg) = parse(&path) {
            assert!(named.iter().any(|n| msg.contains(n)), "the error names none of {named:?}: {msg}");
        }
    })
}

/// Fuzzes a target on mutations of `seed`, in a folder that `setup`
/// prepares (the files beside it that stay valid).
fn fuzz(t: Target, seed: Vec<u8>, setup: impl Fn(&Path)) {
    let target = t.name;
    let clock = std::time::Instant::now();
    let dir = std::env::temp_dir().join(format!("svrf-fuzz-{}-{target}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    setup(&dir);
    run_one(&dir, &t, seed.clone()).unwrap_or_else(|e| panic!("{target}: the valid seed fails: {e}"));
    let regressions = Path::new(env!("CARGO_MANIFEST_DIR")).join("fuzz/regressions").join(target);
    let mut replayed = 0;
    for f in std::fs::read_dir(&regressions).into_iter().flatten().flatten() {
        let bytes = std::fs::read(f.path()).unwrap();
        run_one(&dir, &t, bytes).unwrap_or_else(|e| panic!("{target}: regression {}: {e}", f.path().display()));
        replayed += 1;
    }
    let config = Config { cases: cases(), failure_persistence: None, max_shrink_iters: 256, ..Config::default() };
    let key: Vec<u8> = target.bytes().cycle().take(32).collect();
    let mut runner = TestRunner::new_with_rng(config, TestRng::from_seed(RngAlgorithm::ChaCha, &key));
    let seed = Arc::new(seed);
    let strategy = proptest::collection::vec(mutate::mutation(), 1..6);
    let result = runner.run(&strategy, |ms| {
        let bytes = mutate::apply(&seed, &ms);
        run_one(&dir, &t, bytes).map_err(TestCaseError::fail)
    });
    std::fs::remove_dir_all(&dir).unwrap();
    if let Err(e) = result {
        panic!("{target}: {e}");
    }
    println!("{target}: {} cases and {replayed} regressions in {:.1} s", cases(), clock.elapsed().as_secs_f64());
}

fn text<E: std::fmt::Display>(r: Result<impl Sized, E>) -> Result<(), String> {
    r.map(|_| ()).map_err(|e| e.to_string())
}

fn mesh(p: &Path) -> Result<(), String> {
    text(scene::import::load_mesh(p, Default::default()))
}

#[test]
fn obj() {
    let t = Target { name: "obj", file: "car.obj", named: &["car.obj"], parse: mesh };
    fuzz(t, seeds::OBJ.into(), |d| std::fs::write(d.join("car.mtl"), seeds::MTL).unwrap());
}

#[test]
fn mtl() {
    // The OBJ stays valid and reads the mutated material library.
    let t = Target {
        name: "mtl",
        file: "car.mtl",
        named: &["car.mtl", "car.obj"],
        parse: |p| mesh(&p.with_file_name("car.obj")),
    };
    fuzz(t, seeds::MTL.into(), |d| std::fs::write(d.join("car.obj"), seeds::OBJ).unwrap());
}

#[test]
fn glb() {
    fuzz(Target { name: "glb", file: "car.glb", named: &["car.glb"], parse: mesh }, seeds::glb(), |_| {});
}

fn scene_file(p: &Path) -> Result<(), String> {
    text(scene::config::SceneConfig::load(p))
}

#[test]
fn scene_json() {
    let t = Target { name: "scene-json", file: "scene.json", named: &["scene.json"], parse: scene_file };
    fuzz(t, seeds::scene_json(), |_| {});
}

#[test]
fn scene_toml() {
    let t = Target { name: "scene-toml", file: "scene.toml", named: &["scene.toml"], parse: scene_file };
    fuzz(t, seeds::scene_toml(), |_| {});
}

#[test]
fn split_json() {
    let t = Target {
        name: "split-json",
        file: "split.json",
        named: &["split.json"],
        parse: |p| text(scene::dataset::cars::Split::load(p.parent().unwrap())),
    };
    fuzz(t, std::fs::read(seeds::dataset().join("split.json")).unwrap(), |_| {});
}

#[test]
fn transforms_json() {
    let t = Target {
        name: "transforms-json",
        file: "transforms.json",
        named: &["transforms.json"],
        parse: |p| text(scene::dataset::nerf_synthetic::read(p.parent().unwrap(), false)),
    };
    fuzz(t, std::fs::read(seeds::dataset_car().join("transforms.json")).unwrap(), |_| {});
}

#[test]
fn png() {
    let t = Target {
        name: "png",
        file: "view.png",
        named: &["view.png"],
        parse: |p| text(geometry::image::Image::load(p)),
    };
    fuzz(t, std::fs::read(seeds::dataset_car().join("canonical/canonical.png")).unwrap(), |_| {});
}

#[test]
fn drawing() {
    let t = Target {
        name: "drawing",
        file: "drawing.png",
        named: &["drawing.png"],
        parse: |p| text(nerf::prior::drawing::Drawing::read(p)),
    };
    fuzz(t, std::fs::read(seeds::dataset_car().join("canonical/canonical.png")).unwrap(), |_| {});
}

#[test]
fn checkpoint() {
    let t = Target {
        name: "checkpoint",
        file: "checkpoint.safetensors",
        named: &["checkpoint.safetensors"],
        parse: |p| text(nerf::train::Trainer::load(p.parent().unwrap())),
    };
    fuzz(t, seeds::checkpoint(), |_| {});
}

/// The seeds' folder, made once per process.
pub fn scratch() -> PathBuf {
    std::env::temp_dir().join(format!("svrf-fuzz-seeds-{}", std::process::id()))
}

/// A PNG of a header (with valid CRCs), no pixels and an end: `w`×`h` RGBA.
fn header_only_png(w: u32, h: u32) -> Vec<u8> {
    fn crc32(bytes: &[u8]) -> u32 {
        let mut c = !0u32;
        for &b in bytes {
            c ^= b as u32;
            for _ in 0..8 {
                c = if c & 1 == 1 { 0xEDB8_8320 ^ (c >> 1) } else { c >> 1 };
            }
        }
        !c
    }
    let chunk = |kind: &[u8], data: &[u8]| {
        let mut body = kind.to_vec();
        body.extend(data);
        let mut out = (data.len() as u32).to_be_bytes().to_vec();
        out.extend(&body);
        out.extend(crc32(&body).to_be_bytes());
        out
    };
    let mut ihdr = w.to_be_bytes().to_vec();
    ihdr.extend(h.to_be_bytes());
    ihdr.extend([8, 6, 0, 0, 0]);
    let mut png = b"\x89PNG\r\n\x1a\n".to_vec();
    png.extend(chunk(b"IHDR", &ihdr));
    // An empty zlib stream: enough for a decoder to read the header and stop.
    png.extend(chunk(b"IDAT", &[0x78, 0x9c, 0x03, 0x00, 0x00, 0x00, 0x00, 0x01]));
    png.extend(chunk(b"IEND", &[]));
    png
}

/// Hard case: a few dozen bytes that declare a huge image are refused from
/// the header, naming the file, within the memory rule: neither the
/// decoder nor our f32 copy allocates what the header asks for.
#[test]
fn a_png_declaring_huge_dimensions_is_refused_without_the_memory() {
    let dir = scratch().join("huge");
    std::fs::create_dir_all(&dir).unwrap();
    for (w, h, needle) in [(100_000, 100_000, "megapixels"), (6000, 6000, "more than"), (1, 1, "")] {
        let png = header_only_png(w, h);
        let path = dir.join(format!("huge-{w}.png"));
        std::fs::write(&path, &png).unwrap();
        let name = path.file_name().unwrap().to_string_lossy().into_owned();
        harness::run_case(png.len(), harness::CASE_TIME, move || {
            let err = geometry::image::Image::load(&path).unwrap_err().to_string();
            assert!(err.contains(&name) && err.contains(needle), "{err}");
        })
        .unwrap_or_else(|e| panic!("{w}×{h}: {e}"));
    }
}
