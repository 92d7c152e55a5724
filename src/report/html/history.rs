//! Figure 8: the end-effector's deviation |d|(t) of three designs of the sample, the best,
//! the median and the worst by the study's first output, simulated again for the page with
//! the same model ([`History`]).

use plotters::prelude::*;
use serde_json::Value;

use super::plot::{self, palette, FONT, WIDTH};
use super::{escape, outputs, Designs, Figure};
use crate::report::history::History;

/// Samples per history.
const SAMPLES: f64 = 600.0;
/// Width of the legend beside the plot, px.
const LEGEND_WIDTH: u32 = 90;

/// The designs drawn: (label, design index, output value), best, median and worst of the
/// finished designs by `output`.
pub fn picks(designs: &Designs, output: &str) -> Vec<(&'static str, usize, f64)> {
    let mut done: Vec<(usize, f64)> = (0..designs.len())
        .map(|k| (k, designs.output(k, output)))
        .filter(|(_, v)| v.is_finite())
        .collect();
    done.sort_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)));
    if done.is_empty() {
        return Vec::new();
    }
    let n = done.len();
    [("best", 0), ("median", (n - 1) / 2), ("worst", n - 1)]
        .into_iter()
        .map(|(l, i)| (l, done[i].0, done[i].1))
        .collect()
}

pub fn figure(report: &Value, designs: Result<&Designs, String>) -> Figure {
    let title = "Time history of the best, median and worst designs";
    let designs = match designs {
        Ok(d) => d,
        Err(why) => {
            return Figure::note(
                title,
                &format!("Needs the designs' values, kept in the study's store: {why}."),
            )
        }
    };
    if !designs.is_arm() {
        return Figure::note(
            title,
            "The study's model is an analytic test function: it has no time history.",
        );
    }
    let Some(first) = outputs(report).into_iter().next() else {
        return Figure::note(title, "The report has no output.");
    };
    let mut series = Vec::new();
    let mut described = Vec::new();
    for (label, k, value) in picks(designs, first.name) {
        let Some(params) = designs.arm_params(k) else {
            continue;
        };
        let dt = (params.duration + params.settle) / SAMPLES;
        match History::sample(&params, dt) {
            Ok(h) => {
                let pts: Vec<(f64, f64)> = h
                    .samples
                    .iter()
                    .map(|s| (s.t, 1e3 * s.deflection[0].hypot(s.deflection[1])))
                    .collect();
                let dims: Vec<String> = designs
                    .study
                    .factors
                    .iter()
                    .zip(designs.design.point(k))
                    .map(|(f, v)| format!("{} {}", f.name, plot::num(*v, 3)))
                    .collect();
                described.push(format!(
                    "{label} (design {k}, {} = {} {}): {}",
                    first.name,
                    plot::num(value, 3),
                    first.unit,
                    dims.join(", ")
                ));
                series.push((label, pts));
            }
            Err(e) => described.push(format!("{label} (design {k}): simulation failed: {e}")),
        }
    }
    if series.is_empty() {
        return Figure::note(
            title,
            &format!("No design could be simulated: {}", described.join("; ")),
        );
    }
    let top = series
        .iter()
        .flat_map(|s| s.1.iter().map(|p| p.1))
        .fold(0.0, f64::max);
    let floor = top * 1e-6;
    let end = series
        .iter()
        .flat_map(|s| s.1.last().map(|p| p.0))
        .fold(0.0, f64::max);
    let svg = plot::svg(WIDTH, 380, |root| {
        // The legend goes in a right margin of its own: inside the plot it would cover a
        // trace wherever it sat (three traces over eight decades fill the area).
        let mut chart = ChartBuilder::on(root)
            .margin(12)
            .margin_right(LEGEND_WIDTH + 12)
            .x_label_area_size(42)
            .y_label_area_size(70)
            .build_cartesian_2d(0.0..end, (floor..top * 2.0).log_scale())?;
        chart
            .configure_mesh()
            .light_line_style(plot::LIGHT)
            .x_desc("time t (s)")
            .y_desc("|d|, end-effector deviation (mm, log scale)")
            .y_label_formatter(&|v| plot::num(*v, 1))
            .label_style((FONT, 13))
            .axis_desc_style((FONT, 14))
            .draw()?;
        for (i, (_, pts)) in series.iter().enumerate() {
            let color = palette([2, 0, 3][i % 3]);
            chart.draw_series(LineSeries::new(
                pts.iter().map(|p| (p.0, p.1.max(floor))),
                color.stroke_width(2),
            ))?;
        }
        // The legend, drawn on the figure itself in the right margin (a chart's own legend is
        // clipped to its plotting area).
        let x0 = (WIDTH - LEGEND_WIDTH) as i32;
        for (i, (label, _)) in series.iter().enumerate() {
            let color = palette([2, 0, 3][i % 3]);
            let y = 24 + 20 * i as i32;
            root.draw(&PathElement::new(
                vec![(x0, y), (x0 + 16, y)],
                color.stroke_width(2),
            ))?;
            root.draw(&Text::new(
                label.to_string(),
                (x0 + 22, y - 7),
                (FONT, 13).into_font().color(&BLACK),
            ))?;
        }
        Ok(())
    });
    Figure {
        title: title.into(),
        body: format!("<div class=\"panel\" id=\"fig-8-history\">\n{svg}</div>\n"),
        caption: escape(&format!(
            "The distance |d| of the end effector from where a rigid arm would be, against time, for the designs with the lowest, the median and the highest {} of the sample, simulated again for this page (same model and settings); the motion ends at T and the arm then settles. Values below 1e-6 of the largest are drawn at that floor. {}.",
            first.name,
            described.join("; ")
        )),
    }
}
