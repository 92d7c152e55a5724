//! What every figure shares: an SVG canvas from plotters' SVG backend, the palette, index
//! records read from the report, number formats and category labels under an axis.

use std::error::Error;

use plotters::coord::Shift;
use plotters::prelude::*;
use serde_json::Value;

pub type Area<'a> = DrawingArea<SVGBackend<'a>, Shift>;
pub type DrawResult = Result<(), Box<dyn Error>>;

/// Canvas width of a full-width figure, px (the page scales every SVG to its column).
pub const WIDTH: u32 = 900;

pub const FONT: &str = "sans-serif";
pub const S1_COLOR: RGBColor = RGBColor(31, 119, 180);
pub const ST_COLOR: RGBColor = RGBColor(255, 127, 14);
pub const GREY: RGBColor = RGBColor(150, 150, 150);
pub const DARK: RGBColor = RGBColor(60, 60, 60);
/// The minor grid lines.
pub const LIGHT: RGBColor = RGBColor(242, 242, 242);

/// One colour per factor or series (matplotlib's tab10).
pub const PALETTE: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];

/// The series legend every figure draws: a white box with a grey border at `position`.
pub fn legend<'a, CT: CoordTranslate>(
    chart: &mut ChartContext<'a, SVGBackend<'a>, CT>,
    position: SeriesLabelPosition,
    font_size: u32,
) -> DrawResult {
    chart
        .configure_series_labels()
        .position(position)
        .label_font((FONT, font_size))
        .background_style(WHITE.mix(0.9))
        .border_style(GREY)
        .draw()?;
    Ok(())
}

pub fn palette(i: usize) -> RGBColor {
    PALETTE[i % PALETTE.len()]
}

/// Draws a `width` x `height` figure with `draw` and returns its SVG, or an error message
/// where plotters could not draw it.
pub fn svg(width: u32, height: u32, draw: impl FnOnce(&Area) -> DrawResult) -> String {
    let mut out = String::new();
    let result = {
        let root = SVGBackend::with_string(&mut out, (width, height)).into_drawing_area();
        root.fill(&WHITE)
            .map_err(|e| e.into())
            .and_then(|_| draw(&root))
            .and_then(|_| root.present().map_err(|e| e.into()))
    };
    match result {
        Ok(()) => out,
        Err(e) => format!(
            "<p class=\"note\">This figure could not be drawn: {}</p>",
            super::escape(&e.to_string())
        ),
    }
}

/// An index with its interval, as the report writes it.
#[derive(Clone, Copy, Debug)]
pub struct Est {
    pub value: f64,
    pub low: f64,
    pub high: f64,
    pub half_width: f64,
}

impl Est {
    pub fn from(v: &Value) -> Option<Est> {
        Some(Est {
            value: v.get("value")?.as_f64()?,
            low: v.get("ci_low")?.as_f64()?,
            high: v.get("ci_high")?.as_f64()?,
            half_width: v.get("half_width")?.as_f64()?,
        })
    }

    /// Whether the interval contains 0.
    pub fn spans_zero(&self) -> bool {
        self.low <= 0.0 && self.high >= 0.0
    }
}

/// The estimates of a map keyed by factor (or pair) name, in `names` order.
pub fn estimates(map: Option<&Value>, names: &[String]) -> Vec<Option<Est>> {
    names
        .iter()
        .map(|n| map.and_then(|m| m.get(n)).and_then(Est::from))
        .collect()
}

/// A number with `digits` significant digits, without trailing zeros' noise.
pub fn num(v: f64, digits: usize) -> String {
    if !v.is_finite() {
        return "n/a".into();
    }
    if v == 0.0 {
        return "0".into();
    }
    let mag = v.abs().log10().floor() as i32;
    if !(-3..6).contains(&mag) {
        return format!("{:.*e}", digits.saturating_sub(1), v);
    }
    let decimals = (digits as i32 - 1 - mag).max(0) as usize;
    format!("{v:.decimals$}")
}

/// Range covering `values` (finite ones) with a margin of `pad` of its width on each side.
pub fn padded_range(values: impl Iterator<Item = f64>, pad: f64) -> (f64, f64) {
    let (lo, hi) = values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
            (lo.min(v), hi.max(v))
        });
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    let w = if hi > lo {
        hi - lo
    } else {
        lo.abs().max(1.0) * 0.1
    };
    (lo - pad * w, hi + pad * w)
}

/// The axis label of an output on its scale: `log10(ve / m^2 s)` or `md (m)`.
pub fn output_axis(name: &str, unit: &str, scale: &str) -> String {
    let unit = if unit == "1" { "" } else { unit };
    match (scale, unit.is_empty()) {
        ("log10", true) => format!("log10({name})"),
        ("log10", false) => format!("log10({name} / {unit})"),
        (_, true) => name.to_string(),
        (_, false) => format!("{name} ({unit})"),
    }
}

/// Median of `v` (sorted in place); NaN for none.
pub fn median(v: &mut [f64]) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    let m = v.len() / 2;
    if v.len() % 2 == 1 {
        v[m]
    } else {
        0.5 * (v[m - 1] + v[m])
    }
}
