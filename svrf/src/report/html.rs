//! `report.html`: an experiment's `report.md` as one self-contained page
//! (no network, no external scripts: inline CSS and JS, the images beside
//! it), with the turntable of every run: its GIF, and a slider that turns
//! all of a car's runs together through the 36 pre-rendered angles of
//! their `turntable.png` strips.

use crate::error::{ExperimentError, Result};
use crate::output::write;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Frames in a turntable strip (10° apart).
pub const FRAMES: u32 = 36;

const STYLE: &str = "body{font-family:system-ui,sans-serif;max-width:1200px;margin:2em auto;padding:0 1em;color:#222}\
table{border-collapse:collapse;margin:1em 0}td,th{border:1px solid #bbb;padding:.25em .6em;text-align:right}\
th{background:#eee}td:first-child{text-align:left}img{max-width:100%;image-rendering:pixelated}\
.turn{display:flex;flex-wrap:wrap;gap:1em;align-items:flex-end}.turn figure{margin:0;text-align:center}\
.strip{background-repeat:no-repeat;image-rendering:pixelated}code{background:#f3f3f3;padding:0 .2em}";

const SCRIPT: &str = "document.querySelectorAll('input.angle').forEach(function(s){\
s.addEventListener('input',function(){var k=+s.value;\
document.querySelectorAll('.strip[data-car=\"'+s.dataset.car+'\"]').forEach(function(d){\
d.style.backgroundPosition=(-k*d.offsetWidth)+'px 0';});\
document.getElementById(s.id+'-deg').textContent=(k*10)+'°';});});";

/// One run's turntable: its folder relative to the report, and a frame's size.
struct Turntable {
    rel: String,
    frame: (u32, u32),
}

/// Every `<car>/<run>/turntable.png` (and one level deeper, for the
/// demo's `prior/<car>/<run>/`) under `dir`, grouped by car, sorted.
fn turntables(dir: &Path) -> Vec<(String, Vec<Turntable>)> {
    let mut found: Vec<PathBuf> = Vec::new();
    let mut stack = vec![(dir.to_path_buf(), 0)];
    while let Some((d, depth)) = stack.pop() {
        let Ok(entries) = std::fs::read_dir(&d) else { continue };
        for e in entries.flatten() {
            let p = e.path();
            if p.is_dir() && depth < 3 {
                stack.push((p, depth + 1));
            } else if p.file_name().is_some_and(|n| n == "turntable.png") {
                found.push(p);
            }
        }
    }
    found.sort();
    let mut cars: Vec<(String, Vec<Turntable>)> = Vec::new();
    for p in found {
        let Ok(rel) = p.parent().unwrap_or(dir).strip_prefix(dir) else { continue };
        let Ok(img) = geometry::image::Image::load(&p) else { continue };
        let (w, h) = (img.width, img.height);
        let rel = rel.to_string_lossy().replace('\\', "/");
        let car = rel.rsplit_once('/').map_or(String::new(), |(c, _)| c.to_string());
        let t = Turntable { rel, frame: (w / FRAMES, h) };
        match cars.iter_mut().find(|(c, _)| *c == car) {
            Some((_, v)) => v.push(t),
            None => cars.push((car, vec![t])),
        }
    }
    cars
}

fn escape(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}

/// The turntable section: per car, one slider over all its runs.
fn turntable_section(dir: &Path) -> Result<String> {
    let mut s = String::new();
    let cars = turntables(dir);
    if cars.is_empty() {
        return Ok(s);
    }
    writeln!(s, "<h2 id=\"turntables\">Turntables</h2>\n<p>Each run from 36 angles, 10° apart: the slider turns a car's runs together; the GIFs turn by themselves.</p>")?;
    for (k, (car, runs)) in cars.iter().enumerate() {
        let id = format!("angle{k}");
        let car_attr = escape(car);
        writeln!(s, "<h3>{}</h3>", escape(if car.is_empty() { "runs" } else { car }))?;
        writeln!(s, "<p><input type=\"range\" class=\"angle\" id=\"{id}\" data-car=\"{car_attr}\" min=\"0\" max=\"{}\" value=\"0\"> <span id=\"{id}-deg\">0°</span></p>", FRAMES - 1)?;
        writeln!(s, "<div class=\"turn\">")?;
        for t in runs {
            let name = t.rel.rsplit('/').next().unwrap_or(&t.rel);
            let (w, h) = t.frame;
            let rel = escape(&t.rel);
            writeln!(s, "<figure><div class=\"strip\" data-car=\"{car_attr}\" style=\"width:{w}px;height:{h}px;background-image:url('{rel}/turntable.png')\"></div>")?;
            if dir.join(&t.rel).join("turntable.gif").is_file() {
                writeln!(
                    s,
                    "<img src=\"{rel}/turntable.gif\" alt=\"{} turntable\" width=\"{w}\" height=\"{h}\">",
                    escape(name)
                )?;
            }
            writeln!(s, "<figcaption>{}</figcaption></figure>", escape(name))?;
        }
        writeln!(s, "</div>")?;
    }
    Ok(s)
}

/// Writes `dir/report.html` from `dir/report.md` and the runs' turntables.
pub fn write_report_html(dir: &Path, title: &str) -> Result<()> {
    let md_path = dir.join("report.md");
    let md = std::fs::read_to_string(&md_path)
        .map_err(|e| ExperimentError::File { path: md_path.clone(), msg: e.to_string() })?;
    let mut body = String::new();
    let options = pulldown_cmark::Options::ENABLE_TABLES;
    pulldown_cmark::html::push_html(&mut body, pulldown_cmark::Parser::new_ext(&md, options));
    let page = format!(
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>{}</title>\n<style>{STYLE}</style>\n</head>\n<body>\n{body}\n{}\n<script>{SCRIPT}</script>\n</body>\n</html>\n",
        escape(title),
        turntable_section(dir)?
    );
    write(&dir.join("report.html"), page.as_bytes())
}
