//! `omnibot paper`: the paper's three experiments (§4), written up in DIR/report.md.

use crate::PaperPlant;
use crate::pictures::{self, render_failure};
use crate::{Failure, failed};
use anyhow::Context;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use omnibot::render::RenderOptions;
use std::io::IsTerminal;
use std::path::Path;
use std::time::Instant;

pub fn paper(out: &Path, plant: PaperPlant, adapter: Option<&str>) -> Result<(), Failure> {
    use omnibot::report::PlantKind;
    let kinds = match plant {
        PaperPlant::Analytic => vec![PlantKind::Analytic],
        PaperPlant::Rapier => vec![PlantKind::Contact, PlantKind::Rollers],
        PaperPlant::Both => vec![PlantKind::Analytic, PlantKind::Contact, PlantKind::Rollers],
    };
    let mut renderer = pictures::renderer(adapter, &RenderOptions::default())?;
    std::fs::create_dir_all(out)
        .with_context(|| format!("{}: cannot create the output directory", out.display()))
        .map_err(failed)?;
    pictures::check_writable(&out.join("report.md"))?;
    let start = Instant::now();
    let total = 8 * kinds.len() + 3 * kinds.len();
    let bar = ProgressBar::with_draw_target(Some(total as u64), ProgressDrawTarget::hidden());
    if std::io::stderr().is_terminal() {
        bar.set_draw_target(ProgressDrawTarget::stderr());
    }
    bar.set_style(
        ProgressStyle::with_template("{spinner} paper [{bar:30}] {pos}/{len} {msg} eta {eta}")
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    let progress = |msg: &str| {
        bar.inc(1);
        bar.set_message(msg.to_string());
    };
    let path = omnibot::report::write_report(out, &kinds, &mut renderer, &progress).map_err(
        |e| match e {
            omnibot::report::ReportError::Render(r) => render_failure(r),
            other => failed(other),
        },
    )?;
    bar.finish_and_clear();
    outln!(
        "wrote {} and its figures in {:.1} s",
        path.display(),
        start.elapsed().as_secs_f64()
    );
    Ok(())
}
