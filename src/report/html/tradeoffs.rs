//! Figure 6: the Pareto front of each output against the arm's mass, from the report's
//! `tradeoffs` section, with the best design under each mass budget labelled by its
//! dimensions (and every design as a grey cloud where the store is there).

use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use serde_json::Value;

use super::plot::{self, DARK, FONT, GREY, ST_COLOR, WIDTH};
use super::{escape, outputs, Designs, Figure};

/// A design's dimensions as a label: lengths and widths in cm, thicknesses in mm.
pub fn dimensions(d: &Value) -> String {
    let g = |k: &str| d[k].as_f64().unwrap_or(f64::NAN);
    format!(
        "{:.0}x{:.1}x{:.1} / {:.0}x{:.1}x{:.1}",
        g("L1") * 100.0,
        g("T1") * 1000.0,
        g("W1") * 100.0,
        g("L2") * 100.0,
        g("T2") * 1000.0,
        g("W2") * 100.0
    )
}

/// The feasible optimised designs of the report's `optimization` section that minimise
/// `output`, as (mass, output) by mass: the front the optimiser reached, beside the sampled one.
fn optimised_front(report: &Value, output: &str) -> Vec<(f64, f64)> {
    let Some(section) = report
        .get("optimization")
        .filter(|s| s["minimize"].as_str() == Some(output))
    else {
        return Vec::new();
    };
    let mut points: Vec<(f64, f64)> = section["budgets"]
        .as_array()
        .into_iter()
        .flatten()
        .filter(|b| b["feasible"] == true)
        .filter_map(|b| {
            let d = &b["design"];
            Some((d["mass"].as_f64()?, d["outputs"][output].as_f64()?))
        })
        .collect();
    points.sort_by(|a, b| a.0.total_cmp(&b.0));
    points
}

pub fn figure(report: &Value, designs: Option<&Designs>) -> Figure {
    let title = "Pareto front of each output against the arm's mass";
    let Some(section) = report.get("tradeoffs") else {
        return Figure::note(
            title,
            "The report has no trade-off analysis: mass is defined for the flexible-arm model (with report.tradeoffs = true) only.",
        );
    };
    let mut body = String::new();
    for o in outputs(report) {
        let Some(t) = section.get(o.name) else {
            continue;
        };
        let point = |d: &Value| Some((d["mass"].as_f64()?, d["value"].as_f64()?));
        let front: Vec<(f64, f64)> = t["pareto_front"]
            .as_array()
            .map(|a| a.iter().filter_map(point).collect())
            .unwrap_or_default();
        if front.is_empty() {
            continue;
        }
        // Distinct budget picks with their budgets.
        let mut picks: Vec<(f64, &Value)> = Vec::new();
        for b in t["mass_budgets"].as_array().into_iter().flatten() {
            let (Some(budget), Some(best)) = (b["mass_budget"].as_f64(), b.get("best")) else {
                continue;
            };
            if best.is_object() && !picks.iter().any(|(_, p)| p["index"] == best["index"]) {
                picks.push((budget, best));
            }
        }
        let cloud: Vec<(f64, f64)> = designs
            .map(|d| {
                (0..d.len())
                    .map(|k| (d.output(k, "mass"), d.output(k, o.name)))
                    .filter(|p| p.0.is_finite() && p.1 > 0.0)
                    .collect()
            })
            .unwrap_or_default();
        let optimised = optimised_front(report, o.name);
        let log = front
            .iter()
            .chain(&cloud)
            .chain(&optimised)
            .all(|p| p.1 > 0.0);
        let all = || front.iter().chain(&cloud).chain(&optimised);
        let (m0, m1) = plot::padded_range(all().map(|p| p.0), 0.04);
        let unit = t["unit"].as_str().unwrap_or(o.unit);
        let y_desc = format!(
            "{} ({unit}{})",
            o.name,
            if log { ", log scale" } else { "" }
        );
        let svg = plot::svg(WIDTH, 400, |root| {
            let label_style = TextStyle::from((FONT, 12).into_font())
                .color(&DARK)
                .pos(Pos::new(HPos::Left, VPos::Bottom));
            macro_rules! draw {
                ($chart:expr) => {{
                    let mut chart = $chart;
                    chart
                        .configure_mesh()
                        .light_line_style(plot::LIGHT)
                        .x_desc("arm mass, both links (kg)")
                        .y_desc(y_desc.clone())
                        .y_label_formatter(&|v| plot::num(*v, 2))
                        .label_style((FONT, 13))
                        .axis_desc_style((FONT, 14))
                        .draw()?;
                    chart.draw_series(
                        cloud
                            .iter()
                            .step_by(cloud.len().div_ceil(3000).max(1))
                            .map(|p| Circle::new(*p, 2, GREY.mix(0.3).filled())),
                    )?;
                    let mut steps = Vec::new();
                    for (i, p) in front.iter().enumerate() {
                        if i > 0 {
                            steps.push((p.0, front[i - 1].1));
                        }
                        steps.push(*p);
                    }
                    chart
                        .draw_series(LineSeries::new(steps, ST_COLOR.stroke_width(2)))?
                        .label("Pareto front (no design is lighter and better)")
                        .legend(|(x, y)| {
                            PathElement::new(vec![(x, y), (x + 14, y)], ST_COLOR.stroke_width(2))
                        });
                    chart
                        .draw_series(front.iter().map(|p| Circle::new(*p, 4, ST_COLOR.filled())))?;
                    for (budget, pick) in &picks {
                        if let Some(p) = point(pick) {
                            chart.draw_series(std::iter::once(Circle::new(
                                p,
                                6,
                                BLACK.stroke_width(2),
                            )))?;
                            // Right of the marker and above it, clear of the front's step
                            // that comes down to it from the left.
                            chart.draw_series(std::iter::once(
                                EmptyElement::at(p)
                                    + Text::new(
                                        format!(
                                            "<= {} kg: {}",
                                            plot::num(*budget, 2),
                                            dimensions(pick)
                                        ),
                                        (10, -6),
                                        label_style.clone(),
                                    ),
                            ))?;
                        }
                    }
                    if !optimised.is_empty() {
                        chart
                            .draw_series(LineSeries::new(optimised.clone(), BLACK.stroke_width(2)))?
                            .label("optimised: one design per budget of optimize")
                            .legend(|(x, y)| {
                                PathElement::new(vec![(x, y), (x + 14, y)], BLACK.stroke_width(2))
                            });
                        chart.draw_series(
                            optimised
                                .iter()
                                .map(|p| TriangleMarker::new(*p, 7, BLACK.filled())),
                        )?;
                    }
                    plot::legend(&mut chart, SeriesLabelPosition::UpperRight, 13)?;
                }};
            }
            let builder = || {
                let mut b = ChartBuilder::on(root);
                b.margin(14).x_label_area_size(42).y_label_area_size(72);
                b
            };
            if log {
                let lo = all().map(|p| p.1).fold(f64::INFINITY, f64::min);
                let hi = all().map(|p| p.1).fold(0.0, f64::max);
                draw!(builder().build_cartesian_2d(m0..m1, (lo / 1.5..hi * 1.5).log_scale())?);
            } else {
                let (y0, y1) = plot::padded_range(all().map(|p| p.1), 0.05);
                draw!(builder().build_cartesian_2d(m0..m1, y0..y1)?);
            }
            Ok(())
        });
        body.push_str(&format!(
            "<div class=\"panel\" id=\"fig-6-{}\"><h3>{}</h3>\n{svg}</div>\n",
            escape(o.name),
            escape(&y_desc)
        ));
    }
    if body.is_empty() {
        return Figure::note(title, "The trade-off section lists no output.");
    }
    Figure {
        title: title.into(),
        body,
        caption: escape(&format!(
            "Orange: the designs no other sampled design beats in both mass and output (raw output, lower is better); {}circled: the best design under each mass budget, labelled budget: L1 x T1 x W1 / L2 x T2 x W2 (lengths and widths in cm, thicknesses in mm). Moving right along the front buys a lower output with mass.{}",
            if designs.is_some() { "grey: every design; " } else { "" },
            if report.get("optimization").is_some() { " Black triangles, joined: the optimised design of each mass budget of the study's optimize section (the feasible ones)." } else { "" }
        )),
    }
}
