//! Figure 3: convergence of S1 and ST with N, from the report's `convergence` section (the
//! indices of the design's prefixes at N/8, N/4, N/2 and N).

use plotters::prelude::*;
use serde_json::Value;

use super::plot::{self, palette, DrawResult, Est, FONT, WIDTH};
use super::{escape, factor_names, outputs, Figure};

/// Where the y axis is cut: the bands are drawn within [1 - BAND_LIMIT, BAND_LIMIT].
const BAND_LIMIT: f64 = 1.5;

/// The levels of one output: (base samples, S1 per factor, ST per factor).
type Levels = Vec<(f64, Vec<Option<Est>>, Vec<Option<Est>>)>;

fn levels(report: &Value, output: &str, names: &[String]) -> Levels {
    report
        .pointer(&format!("/convergence/{output}"))
        .and_then(Value::as_array)
        .map(|a| {
            a.iter()
                .filter(|l| l.get("error").is_none())
                .filter_map(|l| {
                    Some((
                        l["base_samples"].as_f64()?,
                        plot::estimates(l.get("first_order"), names),
                        plot::estimates(l.get("total_order"), names),
                    ))
                })
                .collect()
        })
        .unwrap_or_default()
}

/// A sentence on how much the indices moved between N/2 and N.
pub fn sentence(report: &Value, output: &str) -> Option<String> {
    let names = factor_names(report);
    let lv = levels(report, output, &names);
    let (a, b) = (lv.get(lv.len().checked_sub(2)?)?, lv.last()?);
    let (change, factor, which) = (0..names.len())
        .flat_map(|i| {
            [("S1", &a.1, &b.1), ("ST", &a.2, &b.2)]
                .into_iter()
                .filter_map(move |(w, x, y)| Some(((y[i]?.value - x[i]?.value).abs(), i, w)))
        })
        .max_by(|x, y| x.0.total_cmp(&y.0))?;
    Some(format!(
        "{output}: from N = {} to N = {} the largest change of an index is {} ({which} of {}); see figure 3.",
        a.0,
        b.0,
        plot::num(change, 2),
        names[factor]
    ))
}

fn panel(
    area: &super::plot::Area,
    title: &str,
    lv: &Levels,
    names: &[String],
    pick: fn(&(f64, Vec<Option<Est>>, Vec<Option<Est>>)) -> &Vec<Option<Est>>,
) -> DrawResult {
    let xs: Vec<f64> = lv.iter().map(|l| l.0.log2()).collect();
    let (x0, x1) = plot::padded_range(xs.iter().copied(), 0.05);
    let (y0, y1) = plot::padded_range(
        lv.iter()
            .flat_map(|l| pick(l).iter().flatten().flat_map(|e| [e.low, e.high]))
            .chain([0.0, 1.0]),
        0.03,
    );
    // The smallest prefixes' intervals can be very wide: cut the axis at [-0.5, 1.5].
    let (y0, y1) = (y0.max(-BAND_LIMIT + 1.0), y1.min(BAND_LIMIT));
    let mut chart = ChartBuilder::on(area)
        .caption(title, (FONT, 16))
        .margin(10)
        .x_label_area_size(40)
        .y_label_area_size(52)
        .build_cartesian_2d(x0..x1, y0..y1)?;
    chart
        .configure_mesh()
        .light_line_style(plot::LIGHT)
        .x_labels(lv.len() + 2)
        .x_label_formatter(&|v| format!("{}", 2f64.powf(*v).round()))
        .x_desc("N, base samples (log scale)")
        .y_desc("index (1)")
        .label_style((FONT, 13))
        .axis_desc_style((FONT, 14))
        .draw()?;
    for (i, name) in names.iter().enumerate() {
        let color = palette(i);
        let pts: Vec<(f64, Est)> = lv
            .iter()
            .zip(&xs)
            .filter_map(|(l, x)| pick(l)[i].map(|e| (*x, e)))
            .collect();
        if pts.is_empty() {
            continue;
        }
        let mut band: Vec<(f64, f64)> = pts.iter().map(|(x, e)| (*x, e.high)).collect();
        band.extend(pts.iter().rev().map(|(x, e)| (*x, e.low)));
        chart.draw_series(std::iter::once(Polygon::new(
            band,
            color.mix(0.12).filled(),
        )))?;
        chart
            .draw_series(LineSeries::new(
                pts.iter().map(|(x, e)| (*x, e.value)),
                color.stroke_width(2),
            ))?
            .label(name.clone())
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 14, y)], color.stroke_width(2))
            });
        chart.draw_series(
            pts.iter()
                .map(|(x, e)| Circle::new((*x, e.value), 3, color.filled())),
        )?;
    }
    super::plot::legend(&mut chart, SeriesLabelPosition::UpperRight, 12)?;
    Ok(())
}

pub fn figure(report: &Value) -> Figure {
    let title = "Convergence of the indices with N";
    let names = factor_names(report);
    if report.get("convergence").is_none() {
        return Figure::note(
            title,
            "This report has no convergence section (it was made by an older flexsa); rerun the study (a complete store computes nothing) to get it.",
        );
    }
    let mut body = String::new();
    for o in outputs(report) {
        let lv = levels(report, o.name, &names);
        if lv.len() < 2 {
            body.push_str(&format!(
                "<p class=\"note\">{}: fewer than two prefixes could be analysed (N too small).</p>\n",
                escape(o.name)
            ));
            continue;
        }
        let svg = plot::svg(WIDTH, 360, |root| {
            let (l, r) = root.split_horizontally(WIDTH / 2);
            panel(&l, "S1, first order", &lv, &names, |l| &l.1)?;
            panel(&r, "ST, total order", &lv, &names, |l| &l.2)?;
            Ok(())
        });
        body.push_str(&format!(
            "<div class=\"panel\" id=\"fig-3-{}\"><h3>{}</h3>\n{svg}</div>\n",
            escape(o.name),
            escape(&o.axis())
        ));
    }
    Figure {
        title: title.into(),
        body,
        caption: escape("Each line is one factor's index computed on the first N/8, N/4, N/2 and N base samples of the same design (no new simulation), with its confidence interval as a band (the axis spans 0 to 1 and the intervals, at most -0.5 to 1.5: a wider band is cut at the axis). Lines that are flat and bands that shrink by about 1/sqrt(2) per doubling mean N was enough to rank the factors; lines still moving at N mean it was not."),
    }
}
