//! Figure 4: each output against each factor over the A and B rows (independent samples),
//! with a running median: the source paper's figures 3-8 and 11-16.

use plotters::prelude::*;
use serde_json::Value;

use super::plot::{self, DrawResult, FONT, S1_COLOR, ST_COLOR, WIDTH};
use super::{escape, outputs, Designs, Figure};

/// Most points drawn per panel (every k-th design beyond it; the median uses all).
pub const MAX_POINTS: usize = 1500;
/// Designs per window of the running median.
const MEDIAN_WINDOWS: usize = 20;

/// The running median of `(x, y)`: the medians of x and y in equal-count windows along x.
pub fn running_median(points: &[(f64, f64)]) -> Vec<(f64, f64)> {
    let mut sorted = points.to_vec();
    sorted.sort_by(|a, b| a.0.total_cmp(&b.0));
    let windows = MEDIAN_WINDOWS.min(sorted.len() / 15).max(1);
    (0..windows)
        .map(|w| {
            let chunk = &sorted[w * sorted.len() / windows..(w + 1) * sorted.len() / windows];
            let mut xs: Vec<f64> = chunk.iter().map(|p| p.0).collect();
            let mut ys: Vec<f64> = chunk.iter().map(|p| p.1).collect();
            (plot::median(&mut xs), plot::median(&mut ys))
        })
        .filter(|p| p.0.is_finite() && p.1.is_finite())
        .collect()
}

/// An output's value of design `k` on its scale (log10 or linear).
pub fn on_scale(designs: &Designs, k: usize, name: &str, scale: &str) -> f64 {
    let v = designs.output(k, name);
    if scale == "log10" {
        if v > 0.0 {
            v.log10()
        } else {
            f64::NAN
        }
    } else {
        v
    }
}

pub fn figure(report: &Value, designs: Result<&Designs, String>) -> Figure {
    let title = "Each output against each factor";
    let designs = match designs {
        Ok(d) => d,
        Err(why) => return Figure::note(title, &format!("Needs every design's values, kept in the study's store: {why}. Make the page with flexsa html REPORT.json --store STORE.")),
    };
    let factors: Vec<(String, String)> = designs
        .study
        .factors
        .iter()
        .map(|f| (f.name.clone(), f.unit.to_string()))
        .collect();
    let rows = designs.independent_rows();
    let cols = 3usize;
    let grid_rows = factors.len().div_ceil(cols);
    let mut body = String::new();
    for o in outputs(report) {
        let ys: Vec<f64> = rows
            .iter()
            .map(|&k| on_scale(designs, k, o.name, o.scale))
            .collect();
        let svg = plot::svg(WIDTH, 250 * grid_rows as u32, |root| {
            let areas = root.split_evenly((grid_rows, cols));
            for (i, ((fname, unit), area)) in factors.iter().zip(&areas).enumerate() {
                let pts: Vec<(f64, f64)> = rows
                    .iter()
                    .zip(&ys)
                    .map(|(&k, &y)| (designs.design.point(k)[i], y))
                    .filter(|p| p.0.is_finite() && p.1.is_finite())
                    .collect();
                draw_panel(area, fname, unit, &o.axis(), &pts)?;
            }
            Ok(())
        });
        body.push_str(&format!(
            "<div class=\"panel\" id=\"fig-4-{}\"><h3>{}</h3>\n{svg}</div>\n",
            escape(o.name),
            escape(&o.axis())
        ));
    }
    Figure {
        title: title.into(),
        body,
        caption: escape(&format!(
            "Each dot is one design of the A and B matrices ({} independent samples; at most {MAX_POINTS} drawn per panel), the output on its scale against one factor in SI units; the orange line is the running median. A clear trend of the median means a strong first-order effect; a wide vertical spread at every x means the other factors (and interactions) dominate.",
            rows.len()
        )),
    }
}

fn draw_panel(
    area: &plot::Area,
    factor: &str,
    unit: &str,
    y_desc: &str,
    pts: &[(f64, f64)],
) -> DrawResult {
    let (x0, x1) = plot::padded_range(pts.iter().map(|p| p.0), 0.03);
    let (y0, y1) = plot::padded_range(pts.iter().map(|p| p.1), 0.05);
    let mut chart = ChartBuilder::on(area)
        .margin(8)
        .x_label_area_size(36)
        .y_label_area_size(48)
        .build_cartesian_2d(x0..x1, y0..y1)?;
    chart
        .configure_mesh()
        .light_line_style(plot::LIGHT)
        .x_labels(5)
        .y_labels(5)
        .x_label_formatter(&|v| plot::num(*v, 3))
        .x_desc(if unit.is_empty() {
            factor.to_string()
        } else {
            format!("{factor} ({unit})")
        })
        .y_desc(y_desc)
        .label_style((FONT, 12))
        .axis_desc_style((FONT, 13))
        .draw()?;
    let stride = pts.len().div_ceil(MAX_POINTS).max(1);
    chart.draw_series(
        pts.iter()
            .step_by(stride)
            .map(|p| Circle::new(*p, 2, S1_COLOR.mix(0.35).filled())),
    )?;
    chart.draw_series(LineSeries::new(
        running_median(pts),
        ST_COLOR.stroke_width(3),
    ))?;
    Ok(())
}
