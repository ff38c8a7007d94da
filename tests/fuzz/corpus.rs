//! The bad-input corpus (`tests/corpus/`): one committed file a case, each
//! refused with an error that names the file and says what is wrong, within
//! the harness's rules (no panic, no hang, bounded memory).

use crate::{harness, text};
use std::path::{Path, PathBuf};

/// Which reader a corpus file goes through.
#[derive(Clone, Copy, Debug)]
enum Reader {
    Transforms,
    Image,
    Mesh,
    Checkpoint,
    Scene,
    Split,
}

fn read(reader: Reader, path: &Path) -> Result<(), String> {
    let dir = path.parent().unwrap();
    match reader {
        Reader::Transforms => text(scene::dataset::nerf_synthetic::read(dir, true)),
        Reader::Image => text(geometry::image::Image::load(path)),
        Reader::Mesh => text(scene::import::load_mesh(path, Default::default())),
        Reader::Checkpoint => text(nerf::train::Trainer::load(dir)),
        Reader::Scene => text(scene::config::SceneConfig::load(path)),
        Reader::Split => text(scene::dataset::cars::Split::load(dir)),
    }
}

/// (file under tests/corpus, its reader, the file the error must name, what it must say).
const CASES: &[(&str, Reader, &str, &str)] = &[
    ("transforms/escape/transforms.json", Reader::Transforms, "transforms.json", "leaves the dataset's folder"),
    // JSON has no infinity: 1e39 overflows f32 and is refused as out of range.
    ("transforms/infinite-pose/transforms.json", Reader::Transforms, "transforms.json", "out of range"),
    ("transforms/singular-pose/transforms.json", Reader::Transforms, "transforms.json", "rigid transform"),
    ("transforms/zero-fov/transforms.json", Reader::Transforms, "transforms.json", "field of view"),
    ("transforms/mixed-sizes/transforms.json", Reader::Transforms, "r_1.png", "16"),
    ("image/text.jpg", Reader::Image, "text.jpg", "not a readable image"),
    ("image/truncated.png", Reader::Image, "truncated.png", "not a readable image"),
    ("mesh/index-zero.obj", Reader::Mesh, "index-zero.obj", "OBJ"),
    ("mesh/index-out-of-range.obj", Reader::Mesh, "index-out-of-range.obj", ""),
    ("mesh/nan-vertex.obj", Reader::Mesh, "nan-vertex.obj", ""),
    ("mesh/truncated.glb", Reader::Mesh, "truncated.glb", "glTF"),
    ("mesh/bad-magic.glb", Reader::Mesh, "bad-magic.glb", "glTF"),
    ("checkpoint/empty/checkpoint.safetensors", Reader::Checkpoint, "checkpoint.safetensors", ""),
    ("checkpoint/corrupt/checkpoint.safetensors", Reader::Checkpoint, "checkpoint.safetensors", "safetensors"),
    ("scene/malformed.toml", Reader::Scene, "malformed.toml", "malformed scene TOML"),
    ("scene/unknown-field.json", Reader::Scene, "unknown-field.json", "shadowz"),
    ("split/malformed/split.json", Reader::Split, "split.json", "malformed split file"),
    ("split/escape/split.json", Reader::Split, "split.json", "not a folder beside"),
];

#[test]
fn every_file_of_the_bad_input_corpus_is_a_clear_error() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("corpus");
    let mut failures = Vec::new();
    for &(rel, reader, named, says) in CASES {
        let path: PathBuf = root.join(rel);
        assert!(path.is_file(), "{rel}: not in the corpus");
        let len = std::fs::metadata(&path).unwrap().len() as usize;
        let outcome = harness::run_case(len, harness::CASE_TIME, move || match read(reader, &path) {
            Ok(()) => panic!("read as valid"),
            Err(e) => assert!(e.contains(named) && e.contains(says), "the error lacks {named:?} or {says:?}: {e}"),
        });
        if let Err(e) = outcome {
            failures.push(format!("{rel}: {e}"));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
