//! Figure 5: each output against the ratio R = L1 L2 / (T1 T2 W1 W2) on a log axis, from the
//! report's `ratio` section: the bins' median with the 10-90 % band and the optimum's
//! interval shaded.

use plotters::prelude::*;
use serde_json::Value;

use super::plot::{self, FONT, S1_COLOR, WIDTH};
use super::{escape, outputs, Figure};

pub fn figure(report: &Value) -> Figure {
    let title = "Each output against the ratio R";
    let Some(section) = report.pointer("/ratio/outputs") else {
        return Figure::note(
            title,
            "The report has no ratio analysis: R = L1 L2 / (T1 T2 W1 W2) needs the flexible-arm model with at least one of the six dimensions varied (a factor or a derived field), and report.ratio not set to false.",
        );
    };
    let mut body = String::new();
    let mut verdicts = Vec::new();
    for o in outputs(report) {
        let Some(r) = section.get(o.name) else {
            continue;
        };
        // (R in 1/cm^2 at the bin's centre, median, p10, p90).
        let bins: Vec<(f64, f64, f64, f64)> = r["bins"]
            .as_array()
            .map(|a| {
                a.iter()
                    .filter_map(|b| {
                        Some((
                            10f64.powf(b["log10_r_cm2"].as_f64()?),
                            b["median"].as_f64()?,
                            b["p10"].as_f64()?,
                            b["p90"].as_f64()?,
                        ))
                    })
                    .collect()
            })
            .unwrap_or_default();
        let range = r["sampled_r_cm2"]
            .as_array()
            .and_then(|a| Some((a.first()?.as_f64()?, a.get(1)?.as_f64()?)));
        let (Some((r0, r1)), false) = (range, bins.is_empty()) else {
            continue;
        };
        let opt = &r["optimum_median"];
        let opt_ci = (
            opt.pointer("/r_cm2/ci_low").and_then(Value::as_f64),
            opt.pointer("/r_cm2/ci_high").and_then(Value::as_f64),
        );
        let verdict = if opt["interior"].as_bool() == Some(true) {
            "an interior optimum"
        } else if opt["at_edge"].as_bool() == Some(true) {
            "at the edge of the sampled range (no interior optimum)"
        } else {
            "not resolved"
        };
        verdicts.push(format!(
            "{}: the lowest median is {verdict}{}",
            o.name,
            r["summary"]
                .as_str()
                .map(|s| format!(" ({s})"))
                .unwrap_or_default()
        ));
        let (y0, y1) = plot::padded_range(bins.iter().flat_map(|b| [b.2, b.3]), 0.05);
        let svg = plot::svg(WIDTH, 360, |root| {
            let mut chart = ChartBuilder::on(root)
                .margin(12)
                .x_label_area_size(42)
                .y_label_area_size(64)
                .build_cartesian_2d((r0..r1).log_scale(), y0..y1)?;
            chart
                .configure_mesh()
                .light_line_style(plot::LIGHT)
                .x_desc("R = L1 L2 / (T1 T2 W1 W2) (1/cm^2, log scale)")
                .y_desc(o.axis())
                .x_labels(6)
                .x_label_formatter(&|v| plot::num(*v, 2))
                .label_style((FONT, 13))
                .axis_desc_style((FONT, 14))
                .draw()?;
            if let (Some(a), Some(b)) = opt_ci {
                chart
                    .draw_series(std::iter::once(Rectangle::new(
                        [(a.max(r0), y0), (b.min(r1), y1)],
                        RGBColor(44, 160, 44).mix(0.15).filled(),
                    )))?
                    .label("optimum's interval (lowest median)")
                    .legend(|(x, y)| {
                        Rectangle::new(
                            [(x, y - 5), (x + 14, y + 5)],
                            RGBColor(44, 160, 44).mix(0.3).filled(),
                        )
                    });
            }
            let mut band: Vec<(f64, f64)> = bins.iter().map(|b| (b.0, b.3)).collect();
            band.extend(bins.iter().rev().map(|b| (b.0, b.2)));
            chart
                .draw_series(std::iter::once(Polygon::new(
                    band,
                    S1_COLOR.mix(0.18).filled(),
                )))?
                .label("10-90 % of the designs in the bin")
                .legend(|(x, y)| {
                    Rectangle::new([(x, y - 5), (x + 14, y + 5)], S1_COLOR.mix(0.3).filled())
                });
            chart
                .draw_series(LineSeries::new(
                    bins.iter().map(|b| (b.0, b.1)),
                    S1_COLOR.stroke_width(3),
                ))?
                .label("median of the bin")
                .legend(|(x, y)| {
                    PathElement::new(vec![(x, y), (x + 14, y)], S1_COLOR.stroke_width(3))
                });
            chart.draw_series(
                bins.iter()
                    .map(|b| Circle::new((b.0, b.1), 4, S1_COLOR.filled())),
            )?;
            plot::legend(&mut chart, SeriesLabelPosition::LowerRight, 13)?;
            Ok(())
        });
        body.push_str(&format!(
            "<div class=\"panel\" id=\"fig-5-{}\"><h3>{}</h3>\n{svg}</div>\n",
            escape(o.name),
            escape(&o.axis())
        ));
    }
    if body.is_empty() {
        return Figure::note(title, "The ratio section lists no output.");
    }
    Figure {
        title: title.into(),
        body,
        caption: escape(&format!(
            "The designs are split into bins of equal count along R; the line is each bin's median output (on its scale), the band holds the middle 80 % of the bin's designs, the green shade the bootstrap interval of the R with the lowest median. {}.",
            verdicts.join("; ")
        )),
    }
}
