//! The calibration's plots: the corner plot of the posterior and one plot per target, each as
//! SVG (for the report) and PNG.

use std::path::Path;

use repose_lab::bayes::{Calibrator, Posterior};

use super::file::BayesStudy;
use super::run::BayesRun;
use crate::study::StudyFailure;
use crate::study::report::write_text;

/// The file names and SVG texts of the plots.
pub(super) struct Plots {
    pub(super) corner: Option<String>,
    pub(super) targets: Vec<(String, Option<String>)>,
}

fn write_pair(out: &Path, name: &str, svg: &str, png: &[u8]) -> Result<(), StudyFailure> {
    write_text(&out.join(format!("{name}.svg")), svg)?;
    repose_case::confined::write(out.join(format!("{name}.png")), png)
        .map_err(|e| anyhow::Error::new(e).context(format!("writing {name}.png")))?;
    Ok(())
}

pub(super) fn write_plots(
    study: &BayesStudy,
    calibrator: &Calibrator,
    posterior: &Posterior,
    runs: &[BayesRun],
    mean: &[f64],
    confirmation: &[Vec<f64>],
    out: &Path,
) -> Result<Plots, StudyFailure> {
    use repose_lab::bayes::plots;
    let names: Vec<String> = study.parameters.iter().map(|p| p.name.clone()).collect();
    let ranges: Vec<(f64, f64)> = study.parameters.iter().map(|p| p.range).collect();
    let intervals: Vec<(f64, f64)> = posterior
        .summary
        .marginals
        .iter()
        .map(|m| m.interval_95)
        .collect();
    let corner = match plots::corner(&plots::Corner {
        title: format!("{}: the posterior", study.name),
        names: &names,
        ranges: &ranges,
        samples: &posterior.samples,
        intervals: &intervals,
        means: mean,
        truth: None,
    }) {
        Ok((svg, png)) => {
            write_pair(out, "corner", &svg, &png)?;
            Some(svg)
        }
        Err(_) => None,
    };
    let mut targets = Vec::new();
    for (k, t) in study.targets.iter().enumerate() {
        let gp = &posterior.surrogates[k];
        let slices: Vec<Vec<(f64, f64, f64, f64)>> = (0..names.len())
            .map(|j| {
                (0..=40)
                    .map(|i| {
                        let mut x = mean.to_vec();
                        x[j] = ranges[j].0 + (ranges[j].1 - ranges[j].0) * f64::from(i) / 40.0;
                        let (m, v) = gp.predict(&calibrator.unit(&x));
                        let h = 1.96 * v.sqrt();
                        (x[j], m, m - h, m + h)
                    })
                    .collect()
            })
            .collect();
        let spec = plots::TargetPlot {
            title: format!("{}: target '{}'", study.name, t.name),
            response: t.response_label.clone(),
            names: &names,
            ranges: &ranges,
            runs: runs
                .iter()
                .filter(|r| r.target == k && r.stage != "confirmation")
                .map(|r| (r.values.clone(), r.result.response))
                .collect(),
            measured: (t.target.mean, 1.96 * t.target.uncertainty.variance().sqrt()),
            intervals: &intervals,
            slices,
            confirmation: (!confirmation[k].is_empty())
                .then(|| (confirmation[k].clone(), mean.to_vec())),
        };
        let file = format!("target-{}", k + 1);
        match plots::target(&spec) {
            Ok((svg, png)) => {
                write_pair(out, &file, &svg, &png)?;
                targets.push((file, Some(svg)));
            }
            Err(_) => targets.push((file, None)),
        }
    }
    Ok(Plots { corner, targets })
}
