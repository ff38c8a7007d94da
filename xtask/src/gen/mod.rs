//! The generators: one function a block name, each reading its result
//! files and writing Markdown with the numbers and where they came from.
//!
//! | block | arguments | writes |
//! |---|---|---|
//! | `compare-table` | a `svrf experiment compare` summary | its methods, one row each |
//! | `heldout-table` | a held-out evaluation's summary | the priors beside the baselines, per pose |
//! | `heldout-headline` | a folder of held-out summaries | the README's rows: the test splits against the baselines |
//! | `compare-deltas` | a comparison summary | each method against its `pixel` row |
//! | `prior-targets` | a comparison summary | each prior method against our targets |
//! | `photo-standins` | the stand-ins' summary | the prior on plain renders of real meshes |
//! | `headline` | | the README's results table |
//! | `views-fit` | a posed-views fit's result | the held-out view and the time |
//! | `render-styles` | the styles' timing passes | what a drawing costs to render |
//! | `prior-cards` | | the shipped priors, from their model cards |
//! | `demo-table` | a demo result file | (a), (a′), (b) on the demo's car |
//! | `demo-time` | a demo result file | how long the demo took |
//! | `ci-time` | a CI result file | how long a clean clone's `.ci/run` took |
//! | `drawings-table` | the drawings result file | the 12 doodles, feed-forward and fine-tuned |
//! | `prior-data-table` | the prior-data folder | the data experiment's priors |
//! | `gradcheck-summary` | a `svrf gradcheck` output | its case counts |
//! | `perf-standing` | | the latest measurement of each speed target |
//! | `shortcut`, `shortcut-many` | a shortcut test's result | what D judges of perfect fakes |
//! | `r1-bias` | the R1 probe's result | exact R1 against the estimate |
//! | `mirror-lights` | the lights probe's result | the mirror against the 180° view |
//! | `real-vs-fake` | the pixels probe's result | renders against the dataset's views |
//! | `markdown` | a result file with a `markdown` table | that table |
//! | `sweep-knobs` | a `sweep.csv` | each knob against the base point |
//! | `sweep-presets` | a `sweep.csv` | the presets |

mod discriminator;
mod experiments;
mod heldout;
mod perf;
mod sweep;

use anyhow::{bail, Result};
use serde_json::Value;
use std::path::{Component, Path, PathBuf};

/// Where a block is written: the repository and the doc's own folder, so
/// links come out relative to the doc.
pub struct Ctx {
    pub root: PathBuf,
    pub doc_dir: PathBuf,
}

impl Ctx {
    /// `rel` (from the root) as a link from the doc.
    pub fn link(&self, rel: &str) -> String {
        relative(&self.doc_dir, &self.root.join(rel))
    }

    /// The source line under a block: the file, and the run's command,
    /// seed, commit and date where the file (or its folder's `run.json`) says them.
    pub fn source(&self, rel: &str) -> Result<String> {
        let file = Path::new(rel);
        let name = file.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
        let mut line = format!("Source: [{name}]({})", self.link(rel));
        let own = crate::read::json(&self.root, rel).ok().filter(|v| v.get("command").is_some());
        let run_rel = file.with_file_name("run.json").to_string_lossy().into_owned();
        let meta = own.or_else(|| crate::read::json(&self.root, &run_rel).ok());
        if let Some(m) = meta {
            line += &provenance(&m);
        }
        Ok(format!("<sub>{line}</sub>"))
    }
}

/// `, `command`, seed S, commit C, YYYY-MM-DD` from a result's own fields.
pub fn provenance(m: &Value) -> String {
    let mut out = String::new();
    if let Some(c) = m["command"].as_str() {
        out += &format!(" · `{c}`");
    }
    match &m["seed"] {
        Value::Number(n) => out += &format!(" · seed {n}"),
        Value::String(s) => out += &format!(" · seeds: {s}"),
        _ => {}
    }
    if let Some(c) = m["commit"].as_str() {
        out += &format!(" · commit {c}");
    }
    if let Some(d) = m["date"].as_str() {
        out += &format!(" · {}", iso_date(d));
    }
    if let Some(s) = m["wall_clock_s"].as_f64() {
        out += &format!(" · {s:.0} s in all");
    }
    out
}

fn iso_date(d: &str) -> String {
    if d.len() == 8 && d.bytes().all(|b| b.is_ascii_digit()) {
        format!("{}-{}-{}", &d[..4], &d[4..6], &d[6..])
    } else {
        d.to_string()
    }
}

/// The path from folder `from` to `to`, both absolute.
fn relative(from: &Path, to: &Path) -> String {
    fn norm(p: &Path) -> Vec<Component<'_>> {
        p.components().filter(|c| !matches!(c, Component::CurDir)).collect()
    }
    let (a, b) = (norm(from), norm(to));
    let common = a.iter().zip(&b).take_while(|(x, y)| x == y).count();
    let mut parts: Vec<String> = vec!["..".into(); a.len() - common];
    parts.extend(b[common..].iter().map(|c| c.as_os_str().to_string_lossy().into_owned()));
    parts.join("/")
}

/// The body of block `name` with `args`.
pub fn render(ctx: &Ctx, name: &str, args: &[&str]) -> Result<String> {
    let one = || -> Result<&str> {
        match args {
            [a] => Ok(a),
            _ => bail!("{name} takes one argument, a path from the repository's root"),
        }
    };
    match name {
        "compare-table" => experiments::compare_table(ctx, one()?),
        "heldout-table" => heldout::table(ctx, one()?),
        "heldout-headline" => heldout::headline(ctx, one()?),
        "headline" => experiments::headline(ctx),
        "views-fit" => experiments::views_fit(ctx, one()?),
        "render-styles" => experiments::render_styles(ctx, one()?),
        "prior-cards" => experiments::prior_cards(ctx),
        "compare-deltas" => experiments::compare_deltas(ctx, one()?),
        "prior-targets" => experiments::prior_targets(ctx, one()?),
        "photo-standins" => experiments::photo_standins(ctx, one()?),
        "demo-table" => experiments::demo_table(ctx, one()?),
        "drawings-table" => experiments::drawings_table(ctx, one()?),
        "prior-data-table" => experiments::prior_data_table(ctx, one()?),
        "gradcheck-summary" => experiments::gradcheck_summary(ctx, one()?),
        "demo-time" => experiments::demo_time(ctx, one()?),
        "ci-time" => experiments::ci_time(ctx, one()?),
        "perf-standing" => perf::standing(ctx),
        "shortcut" => discriminator::shortcut(ctx, one()?),
        "shortcut-many" => discriminator::shortcut_many(ctx, one()?),
        "r1-bias" => discriminator::r1_bias(ctx, one()?),
        "mirror-lights" => discriminator::mirror_lights(ctx, one()?),
        "real-vs-fake" => discriminator::real_vs_fake(ctx, one()?),
        "markdown" => discriminator::markdown(ctx, one()?),
        "sweep-knobs" => sweep::knobs(ctx, one()?),
        "sweep-presets" => sweep::presets(ctx, one()?),
        _ => bail!("no generator named {name}"),
    }
}
