//! Figures 1 and 2: the indices of each output, S1 and ST as bars with their intervals, and
//! the S2 matrix as a heat map.

use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::plot::{self, Area, DrawResult, Est, DARK, FONT, GREY, S1_COLOR, ST_COLOR, WIDTH};
use super::{escape, factor_names, outputs, Figure};
use serde_json::Value;

/// The interval-noise level of an output: the median half-width of its S1 and ST intervals.
/// An index below it cannot be told from zero at this N.
pub fn noise_level(s1: &[Option<Est>], st: &[Option<Est>]) -> f64 {
    let mut hw: Vec<f64> = s1
        .iter()
        .chain(st)
        .flatten()
        .map(|e| e.half_width)
        .collect();
    plot::median(&mut hw)
}

/// Draws `labels` centred under x positions 0, 1, ... of `chart`'s lower edge.
fn category_labels<X, Y>(
    root: &Area,
    chart: &ChartContext<SVGBackend, Cartesian2d<X, Y>>,
    labels: &[String],
    y: f64,
) -> DrawResult
where
    X: Ranged<ValueType = f64>,
    Y: Ranged<ValueType = f64>,
{
    let style = TextStyle::from((FONT, 14).into_font())
        .color(&DARK)
        .pos(Pos::new(HPos::Center, VPos::Top));
    for (i, l) in labels.iter().enumerate() {
        let (px, py) = chart.backend_coord(&(i as f64, y));
        root.draw(&Text::new(l.clone(), (px, py + 6), style.clone()))?;
    }
    Ok(())
}

pub fn first_total(report: &Value) -> Figure {
    let names = factor_names(report);
    let mut body = String::new();
    let mut noise_text = Vec::new();
    for o in outputs(report) {
        let s1 = plot::estimates(o.section.get("first_order"), &names);
        let st = plot::estimates(o.section.get("total_order"), &names);
        let mut order: Vec<usize> = (0..names.len()).collect();
        order.sort_by(|a, b| {
            let v = |i: usize| st[i].map_or(f64::NEG_INFINITY, |e| e.value);
            v(*b).total_cmp(&v(*a))
        });
        let noise = noise_level(&s1, &st);
        noise_text.push(format!("{} {}", o.name, plot::num(noise, 2)));
        let (lo, hi) = plot::padded_range(
            s1.iter()
                .chain(&st)
                .flatten()
                .flat_map(|e| [e.low, e.high])
                .chain([0.0, 1.0]),
            0.03,
        );
        let labels: Vec<String> = order.iter().map(|&i| names[i].clone()).collect();
        let d = names.len() as f64;
        let svg = plot::svg(WIDTH, 380, |root| {
            let mut chart = ChartBuilder::on(root)
                .margin(12)
                .x_label_area_size(36)
                .y_label_area_size(64)
                .build_cartesian_2d(-0.5..d - 0.5, lo..hi)?;
            chart
                .configure_mesh()
                .light_line_style(plot::LIGHT)
                .disable_x_mesh()
                .x_labels(0)
                .y_desc(format!("index of {} (share of variance, 1)", o.axis()))
                .label_style((FONT, 14))
                .axis_desc_style((FONT, 15))
                .draw()?;
            category_labels(root, &chart, &labels, lo)?;
            for (k, (color, est, label)) in [
                (S1_COLOR, &s1, "S1 (first order)"),
                (ST_COLOR, &st, "ST (total order)"),
            ]
            .into_iter()
            .enumerate()
            {
                let shift = if k == 0 { -0.2 } else { 0.2 };
                let bars: Vec<(f64, Est)> = order
                    .iter()
                    .enumerate()
                    .filter_map(|(pos, &i)| est[i].map(|e| (pos as f64 + shift, e)))
                    .collect();
                chart
                    .draw_series(bars.iter().map(|(x, e)| {
                        Rectangle::new(
                            [(x - 0.17, 0.0), (x + 0.17, e.value)],
                            color.mix(0.85).filled(),
                        )
                    }))?
                    .label(label)
                    .legend(move |(x, y)| {
                        Rectangle::new([(x, y - 5), (x + 14, y + 5)], color.filled())
                    });
                chart.draw_series(bars.iter().map(|(x, e)| {
                    PathElement::new(vec![(*x, e.low), (*x, e.high)], DARK.stroke_width(2))
                }))?;
                chart.draw_series(bars.iter().flat_map(|(x, e)| {
                    [e.low, e.high].map(|y| {
                        PathElement::new(vec![(x - 0.06, y), (x + 0.06, y)], DARK.stroke_width(2))
                    })
                }))?;
            }
            chart.draw_series(std::iter::once(PathElement::new(
                vec![(-0.5, 0.0), (d - 0.5, 0.0)],
                BLACK.stroke_width(1),
            )))?;
            if noise.is_finite() {
                chart
                    .draw_series(DashedLineSeries::new(
                        [(-0.5, noise), (d - 0.5, noise)],
                        8,
                        5,
                        GREY.stroke_width(2),
                    ))?
                    .label("interval-noise level")
                    .legend(|(x, y)| {
                        PathElement::new(vec![(x, y), (x + 14, y)], GREY.stroke_width(2))
                    });
            }
            plot::legend(&mut chart, SeriesLabelPosition::UpperRight, 14)?;
            Ok(())
        });
        body.push_str(&format!(
            "<div class=\"panel\" id=\"fig-1-{}\"><h3>{}</h3>\n{svg}</div>\n",
            escape(o.name),
            escape(&o.axis())
        ));
    }
    Figure {
        title: "First-order (S1) and total (ST) Sobol indices".into(),
        body,
        caption: escape(&format!(
            "Each bar is the share of the output's variance (on its scale: log10 where stated) that a factor explains alone (S1) or with all its interactions (ST); factors are sorted by ST, the whiskers are the bootstrap confidence intervals. A gap between ST and S1 means interactions; a bar below the dashed line (the median interval half-width: {}) cannot be told from zero at this N.",
            noise_text.join(", ")
        )),
    }
}

pub fn second_order(report: &Value) -> Figure {
    let names = factor_names(report);
    let d = names.len();
    let title = "Second-order indices S2 (interactions of pairs)";
    let outs = outputs(report);
    if outs.iter().all(|o| o.section.get("second_order").is_none()) {
        return Figure::note(
            title,
            "The study was run without second order (sampling.second_order = false): no S2 to draw.",
        );
    }
    let mut body = String::new();
    for o in outs {
        let Some(map) = o.section.get("second_order") else {
            continue;
        };
        let mut cells = Vec::new();
        for i in 0..d {
            for j in i + 1..d {
                if let Some(e) = map
                    .get(format!("{}:{}", names[i], names[j]))
                    .and_then(Est::from)
                {
                    cells.push((i, j, e));
                }
            }
        }
        let top = cells
            .iter()
            .map(|c| c.2.value.abs())
            .fold(0.05f64, f64::max);
        // Rows L1..(D-1)th factor, columns 2nd..Dth factor: the upper triangle without the diagonal.
        let m = d - 1;
        let size = (90 + 80 * m as u32).min(WIDTH);
        let svg = plot::svg(size, size - 30, |root| {
            let mut chart = ChartBuilder::on(root)
                .margin(12)
                .x_label_area_size(30)
                .y_label_area_size(50)
                .build_cartesian_2d(0.5..m as f64 + 0.5, (m as f64 - 0.5)..-0.5)?;
            chart
                .configure_mesh()
                .disable_mesh()
                .x_labels(0)
                .y_labels(0)
                .draw()?;
            let style = TextStyle::from((FONT, 14).into_font())
                .color(&DARK)
                .pos(Pos::new(HPos::Center, VPos::Top));
            for (j, n) in names.iter().enumerate().skip(1) {
                let (px, py) = chart.backend_coord(&(j as f64, m as f64 - 0.5));
                root.draw(&Text::new(n.clone(), (px, py + 6), style.clone()))?;
            }
            let left = TextStyle::from((FONT, 14).into_font())
                .color(&DARK)
                .pos(Pos::new(HPos::Right, VPos::Center));
            for (i, n) in names.iter().enumerate().take(m) {
                let (px, py) = chart.backend_coord(&(0.5, i as f64));
                root.draw(&Text::new(n.clone(), (px - 6, py), left.clone()))?;
            }
            for (i, j, e) in &cells {
                let (x, y) = (*j as f64, *i as f64);
                let t = (e.value.abs() / top).min(1.0);
                let color = if e.value >= 0.0 {
                    RGBColor(
                        (255.0 - 200.0 * t) as u8,
                        (255.0 - 130.0 * t) as u8,
                        (255.0 - 40.0 * t) as u8,
                    )
                } else {
                    RGBColor(255, (255.0 - 150.0 * t) as u8, (255.0 - 150.0 * t) as u8)
                };
                chart.draw_series(std::iter::once(Rectangle::new(
                    [(x - 0.48, y - 0.48), (x + 0.48, y + 0.48)],
                    color.filled(),
                )))?;
                let text_color = if t > 0.6 { WHITE } else { BLACK };
                let style = TextStyle::from((FONT, 13).into_font())
                    .color(&text_color)
                    .pos(Pos::new(HPos::Center, VPos::Center));
                chart.draw_series(std::iter::once(Text::new(
                    plot::num(e.value, 2),
                    (x, y - 0.1),
                    style.clone(),
                )))?;
                if e.spans_zero() {
                    chart.draw_series(std::iter::once(Text::new(
                        "(0 in CI)".to_string(),
                        (x, y + 0.22),
                        TextStyle::from((FONT, 10).into_font())
                            .color(&text_color)
                            .pos(Pos::new(HPos::Center, VPos::Center)),
                    )))?;
                }
            }
            Ok(())
        });
        body.push_str(&format!(
            "<div class=\"panel\" id=\"fig-2-{}\"><h3>{}</h3>\n{svg}</div>\n",
            escape(o.name),
            escape(&o.axis())
        ));
    }
    Figure {
        title: title.into(),
        body,
        caption: escape("Cell (row i, column j) is S_ij, the share of the output's variance due to the interaction of factors i and j alone (1); blue is positive, red negative, darker is larger. Cells marked \"(0 in CI)\" have a confidence interval that contains 0: that interaction is not resolved at this N."),
    }
}
