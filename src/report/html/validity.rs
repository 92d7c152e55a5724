//! Figure 7: where the model holds: the share of designs outside small-deflection theory
//! (md > 5 % of L1 + L2) and above the yield strength, in bins of R.

use plotters::prelude::*;

use super::plot::{self, FONT, S1_COLOR, ST_COLOR, WIDTH};
use super::{escape, Designs, Figure};

/// Bins of equal count along R.
const BINS: usize = 10;

/// Per bin of R: (median R in 1/cm^2, share outside small deflection, share above yield, count).
pub fn shares(designs: &Designs) -> Vec<(f64, f64, f64, usize)> {
    let mut rows: Vec<(f64, bool, bool)> = (0..designs.len())
        .filter_map(|k| {
            let f = designs.flags(k)?;
            let r = designs.ratio_per_cm2(k);
            r.is_finite()
                .then_some((r, f.outside_small_deflection, f.above_yield))
        })
        .collect();
    rows.sort_by(|a, b| a.0.total_cmp(&b.0));
    let bins = BINS.min(rows.len());
    (0..bins)
        .map(|b| {
            let chunk = &rows[b * rows.len() / bins..(b + 1) * rows.len() / bins];
            let mut r: Vec<f64> = chunk.iter().map(|c| c.0).collect();
            let n = chunk.len() as f64;
            (
                plot::median(&mut r),
                chunk.iter().filter(|c| c.1).count() as f64 / n,
                chunk.iter().filter(|c| c.2).count() as f64 / n,
                chunk.len(),
            )
        })
        .collect()
}

pub fn figure(designs: Result<&Designs, String>) -> Figure {
    let title = "Where the model holds";
    let designs = match designs {
        Ok(d) if !d.is_arm() => {
            return Figure::note(
                title,
                "Validity flags (small deflection, yield) are defined for the flexible-arm model only.",
            )
        }
        Ok(d) => d,
        Err(why) => return Figure::note(title, &format!("Needs every design's flags and dimensions, kept in the study's store: {why}. The counts are in the key findings above.")),
    };
    let s = shares(designs);
    if s.is_empty() {
        return Figure::note(title, "No design with validity flags and a ratio R (the model is not the flexible arm, or no design finished).");
    }
    let (r0, r1) = (s[0].0 * 0.9, s[s.len() - 1].0 * 1.1);
    let svg = plot::svg(WIDTH, 340, |root| {
        let mut chart = ChartBuilder::on(root)
            .margin(12)
            .x_label_area_size(42)
            .y_label_area_size(60)
            .build_cartesian_2d((r0..r1).log_scale(), 0.0..100.0)?;
        chart
            .configure_mesh()
            .light_line_style(plot::LIGHT)
            .x_desc("R = L1 L2 / (T1 T2 W1 W2) (1/cm^2, log scale), bin median")
            .y_desc("share of the bin's designs (%)")
            .x_labels(6)
            .x_label_formatter(&|v| plot::num(*v, 2))
            .label_style((FONT, 13))
            .axis_desc_style((FONT, 14))
            .draw()?;
        for (label, color, pick) in [
            (
                "md > 5 % of L1 + L2 (outside small-deflection theory)",
                S1_COLOR,
                1usize,
            ),
            ("peak root stress above yield", ST_COLOR, 2usize),
        ] {
            let pts: Vec<(f64, f64)> = s
                .iter()
                .map(|b| (b.0, 100.0 * if pick == 1 { b.1 } else { b.2 }))
                .collect();
            chart
                .draw_series(LineSeries::new(pts.clone(), color.stroke_width(3)))?
                .label(label)
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 14, y)], color.stroke_width(3))
                });
            chart.draw_series(pts.iter().map(|p| Circle::new(*p, 4, color.filled())))?;
        }
        plot::legend(&mut chart, SeriesLabelPosition::MiddleRight, 13)?;
        Ok(())
    });
    Figure {
        title: title.into(),
        body: format!("<div class=\"panel\" id=\"fig-7-validity\">\n{svg}</div>\n"),
        caption: escape(&format!(
            "The evaluated designs are split into {} bins of equal count (about {} each) along R; each point is the share of a bin's designs whose maximum deflection md exceeds 5 % of L1 + L2 or whose peak root stress exceeds the yield strength. {}",
            s.len(),
            s[0].3,
            large_deflection_reading(designs)
        )),
    }
}

/// What a large deflection means for this report's model: the geometrically exact formulation
/// describes it (it is checked against an independent peer there, docs/verification.md); the
/// assumed-modes formulation is linear and outside its stated range beyond 5 % of L1 + L2.
fn large_deflection_reading(designs: &Designs) -> &'static str {
    use crate::model::Formulation;
    use crate::study::ModelSpec;
    match &designs.study.model {
        ModelSpec::FlexibleArm { fixed } if fixed.formulation == Formulation::GeometricallyExact => "This study's geometrically exact model holds at large deflection (it agrees with an independent beam model there), so a high deflection share marks floppy designs, not a model outside its range; a high yield share marks designs that would not survive the manoeuvre.",
        _ => "This study's assumed-modes model is linear: where the deflection share is high its numbers are outside the model's stated range (rerun with formulation geometrically_exact); a high yield share marks designs that would not survive the manoeuvre.",
    }
}
