//! Blocks for the discriminator findings: each test or probe's result file
//! as a small table, and the adversarial-science tables as their files hold them.

use super::Ctx;
use crate::read::{json, num, text};
use anyhow::{Context, Result};
use serde_json::Value;

fn rows<'a>(d: &'a Value, rel: &str) -> Result<&'a Vec<Value>> {
    d["rows"].as_array().with_context(|| format!("{rel}: no rows"))
}

/// Perfect fakes of one car: the share D judges fake under each pairing.
pub fn shortcut(ctx: &Ctx, rel: &str) -> Result<String> {
    let d = json(&ctx.root, rel)?;
    let mut out = String::from("| setting | share of perfect fakes judged fake (chance 0.5) |\n|---|---|\n");
    for r in rows(&d, rel)? {
        out += &format!("| {} | {:.3} |\n", text(r, "setting")?, num(r, "accuracy_on_perfect_fakes")?);
    }
    Ok(out + "\n" + &ctx.source(rel)?)
}

/// Perfect fakes of many cars: judged fake, and balanced accuracy, per setting.
pub fn shortcut_many(ctx: &Ctx, rel: &str) -> Result<String> {
    let d = json(&ctx.root, rel)?;
    let mut out = String::from(
        "| pairing | fakes at | rays a pixel | share judged fake | balanced accuracy |\n|---|---|---|---|---|\n",
    );
    for r in rows(&d, rel)? {
        let side = num(r, "rays_per_pixel_side")?;
        out += &format!(
            "| {} | {} | {side}×{side} | {:.3} | {:.3} |\n",
            if r["old_pairing"] == true { "old (own-car)" } else { "matching-aware" },
            if r["fakes_at_real_view_poses"] == true { "real views' poses" } else { "anywhere on the ring" },
            num(r, "share_of_perfect_fakes_judged_fake")?,
            num(r, "balanced_accuracy")?,
        );
    }
    Ok(out + "\n" + &ctx.source(rel)?)
}

/// Exact R1 against the finite-difference estimate at each σ, and the cost.
pub fn r1_bias(ctx: &Ctx, rel: &str) -> Result<String> {
    let d = json(&ctx.root, rel)?;
    let exact = num(&d, "exact")?;
    let mut out =
        format!("Exact R1: {exact:.3}.\n\n| σ | estimate's bias | one draw's std (of exact) |\n|---|---|---|\n");
    for e in d["estimates"].as_array().with_context(|| format!("{rel}: no estimates"))? {
        out += &format!(
            "| {} | {:+.1} % | {:.0} % |\n",
            num(e, "sigma")?,
            100.0 * num(e, "bias_rel")?,
            100.0 * num(e, "fd_std_one_draw")? / exact
        );
    }
    let t = &d["timings"];
    out += &format!(
        "\nA median iteration: {:.2} s exact, {:.2} s with the estimate (both while another run shared the 2 cores).\n\n",
        num(&t["Exact"], "median_iteration_s")?,
        num(&t["FiniteDifference"], "median_iteration_s")?
    );
    Ok(out + &ctx.source(rel)?)
}

/// The mirrored canonical view against the true 180° render, per light rig.
pub fn mirror_lights(ctx: &Ctx, rel: &str) -> Result<String> {
    let d = json(&ctx.root, rel)?;
    let mut out = format!(
        "Over {} cars (100 dB is our cap for identical images):\n\n| lights | PSNR, mean | PSNR, min |\n|---|---|---|\n",
        num(&d, "cars")?
    );
    for r in rows(&d, rel)? {
        out += &format!(
            "| {} | {:.2} dB | {:.2} dB |\n",
            text(r, "lights")?,
            num(r, "psnr_mean_db")?,
            num(r, "psnr_min_db")?
        );
    }
    Ok(out + "\n" + &ctx.source(rel)?)
}

/// The renderer's own 32-px view against the dataset's, per rays a pixel.
pub fn real_vs_fake(ctx: &Ctx, rel: &str) -> Result<String> {
    let d = json(&ctx.root, rel)?;
    let mut out = String::from("| rays a pixel | PSNR against the dataset's view | views |\n|---|---|---|\n");
    for r in rows(&d, rel)? {
        out +=
            &format!("| {} | {:.2} dB | {} |\n", text(r, "rays_per_pixel")?, num(r, "psnr_mean_db")?, num(r, "views")?);
    }
    Ok(out + "\n" + &ctx.source(rel)?)
}

/// A table that the experiment's own tool wrote into its result file.
pub fn markdown(ctx: &Ctx, rel: &str) -> Result<String> {
    let d = json(&ctx.root, rel)?;
    let md = d["markdown"].as_str().with_context(|| format!("{rel}: no markdown"))?;
    Ok(format!("{}\n\n{}", md.trim_end(), ctx.source(rel)?))
}
