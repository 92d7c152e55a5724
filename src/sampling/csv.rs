//! CSV exchange: numeric tables with one header row (names may be quoted), comma separated.

use super::{Layout, RowOrder, SamplingError};

/// A header name as CSV: quoted when it holds a comma or a quote.
pub(crate) fn quote(name: &str) -> String {
    if name.contains([',', '"', '\n']) {
        format!("\"{}\"", name.replace('"', "\"\""))
    } else {
        name.to_string()
    }
}

/// Splits a header row on commas outside double quotes; `""` inside quotes is a literal quote.
fn header_fields(line: &str) -> Vec<String> {
    let (mut fields, mut field, mut quoted) = (Vec::new(), String::new(), false);
    let mut chars = line.chars().peekable();
    while let Some(c) = chars.next() {
        match c {
            '"' if quoted && chars.peek() == Some(&'"') => {
                field.push('"');
                chars.next();
            }
            '"' => quoted = !quoted,
            ',' if !quoted => fields.push(std::mem::take(&mut field).trim().to_string()),
            _ => field.push(c),
        }
    }
    fields.push(field.trim().to_string());
    fields
}

/// Reads model outputs for a design: a header row of output names, then one row per evaluation
/// in `order`, one column per output. An empty field or `NaN` marks a failed evaluation (NaN).
/// Returns the names and, per output, its values in canonical (SALib) order.
pub fn read_outputs_csv<R: std::io::Read>(
    r: R,
    layout: &Layout,
    order: RowOrder,
) -> Result<(Vec<String>, Vec<Vec<f64>>), SamplingError> {
    use std::io::BufRead;
    let csv_err = |line: usize, column: Option<&str>, message: String| SamplingError::Csv {
        line,
        column: column.map(str::to_string),
        message,
    };
    let expected = layout.evaluations();
    let mut lines = std::io::BufReader::new(r).lines();
    let header = match lines.next() {
        Some(h) => h?,
        None => {
            return Err(csv_err(
                1,
                None,
                "the file is empty; expected a header row of output names".into(),
            ))
        }
    };
    let names = header_fields(&header);
    if let Some(pos) = names.iter().position(|n| n.is_empty()) {
        return Err(csv_err(
            1,
            None,
            format!(
                "header field {} is empty; every output column needs a name",
                pos + 1
            ),
        ));
    }
    let mut columns: Vec<Vec<f64>> = vec![Vec::with_capacity(expected); names.len()];
    let mut rows = 0usize;
    for (i, line) in lines.enumerate() {
        let line_no = i + 2;
        let line = line?;
        if line.trim().is_empty() {
            continue;
        }
        rows += 1;
        if rows > expected {
            return Err(csv_err(
                line_no,
                None,
                format!("more data rows than the {expected} evaluations of the design"),
            ));
        }
        let mut count = 0;
        for (c, field) in line.split(',').enumerate() {
            count += 1;
            let Some(name) = names.get(c) else { continue };
            let f = field.trim();
            let v = if f.is_empty() || f.eq_ignore_ascii_case("nan") {
                f64::NAN
            } else {
                f.parse::<f64>().map_err(|_| {
                    csv_err(line_no, Some(name), format!("`{f}` is not a number (use an empty field or NaN for a failed evaluation)"))
                })?
            };
            columns[c].push(v);
        }
        if count != names.len() {
            return Err(csv_err(
                line_no,
                None,
                format!(
                    "{count} fields, but the header names {} outputs",
                    names.len()
                ),
            ));
        }
    }
    if rows != expected {
        return Err(csv_err(
            rows + 1,
            None,
            format!(
                "{rows} data rows, but the design has {expected} evaluations (N = {}, D = {}, second_order = {})",
                layout.base_samples, layout.dim, layout.second_order
            ),
        ));
    }
    if order != RowOrder::Salib {
        let index = layout.canonical_indices(order);
        for col in &mut columns {
            let mut canonical = vec![0.0; expected];
            for (r, &k) in index.iter().enumerate() {
                canonical[k] = col[r];
            }
            *col = canonical;
        }
    }
    Ok((names, columns))
}
