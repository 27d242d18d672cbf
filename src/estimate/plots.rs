//! Pictures of an estimation: measured vs fitted force, measured vs fitted
//! held and final markers, convergence curves (cf. thesis Figs. 6.6–6.9).

use super::{EstimateError, EstimateReport};
use crate::output::plot::{
    write_line_plot, write_markers_plot, Band, LinePlot, MarkerSet, Series, SeriesStyle,
};
use std::path::{Path, PathBuf};

fn perr(e: crate::output::plot::PlotError) -> EstimateError {
    EstimateError::Write {
        path: String::new(),
        message: e.to_string(),
    }
}

/// Writes force.svg, markers.svg, convergence.svg (force fit) and
/// gamma_convergence.svg (held-shape fit).
pub fn write_plots(dir: &Path, r: &EstimateReport) -> Result<Vec<PathBuf>, EstimateError> {
    let d = &r.plot;
    let mut out = Vec::new();
    if !d.t.is_empty() {
        let mut series = vec![
            Series {
                label: "measured".into(),
                x: d.t.clone(),
                y: d.force_measured.clone(),
                style: SeriesStyle::Crosses,
            },
            Series::line(
                format!("fitted ({:?})", r.options.method).to_lowercase(),
                d.t.clone(),
                d.force_fitted.clone(),
            ),
        ];
        if let Some((label, f)) = &d.force_alt {
            series.push(Series::line(label.clone(), d.t.clone(), f.clone()));
        }
        let mut bands = vec![Band {
            label: "push".into(),
            x0: 0.0,
            x1: d.t_push,
        }];
        if d.t_release > d.t_push {
            bands.push(Band {
                label: "hold".into(),
                x0: d.t_push,
                x1: d.t_release,
            });
        }
        let path = dir.join("force.svg");
        write_line_plot(
            &path,
            &LinePlot {
                title: format!("{}: bottom force, measured vs fitted", r.experiment),
                x_label: "t (s)".into(),
                y_label: "force (N)".into(),
                series,
                vertical_bands: bands,
                log_y: false,
            },
        )
        .map_err(perr)?;
        out.push(path);
    }
    let path = dir.join("markers.svg");
    write_markers_plot(
        &path,
        &format!("{}: markers, measured vs fitted", r.experiment),
        &[
            MarkerSet {
                label: "held".into(),
                measured: d.held_measured.clone(),
                fitted: d.held_fitted.clone(),
            },
            MarkerSet {
                label: "final".into(),
                measured: d.final_measured.clone(),
                fitted: d.final_fitted.clone(),
            },
        ],
    )
    .map_err(perr)?;
    out.push(path);
    for (file, prefix, title, unit) in [
        ("convergence.svg", "force", "force fit", "N^2"),
        (
            "gamma_convergence.svg",
            "gamma",
            "held-shape fit (gamma)",
            "m^2",
        ),
    ] {
        let series: Vec<Series> = d
            .convergence
            .iter()
            .filter(|(l, h)| l.starts_with(prefix) && !h.is_empty())
            .map(|(l, h)| {
                Series::line(
                    l.clone(),
                    (0..h.len()).map(|i| i as f64).collect(),
                    h.iter().map(|v| v.max(1e-30)).collect(),
                )
            })
            .collect();
        if series.is_empty() {
            continue;
        }
        let path = dir.join(file);
        write_line_plot(
            &path,
            &LinePlot {
                title: format!("{}: convergence of the {title}", r.experiment),
                x_label: "iteration".into(),
                y_label: format!("objective ({unit})"),
                series,
                vertical_bands: vec![],
                log_y: true,
            },
        )
        .map_err(perr)?;
        out.push(path);
    }
    Ok(out)
}
