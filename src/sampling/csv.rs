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

/// Writes designs as CSV: a header of `names`, then one row per design of `points` (row-major,
/// `names.len()` values each) in Rust's shortest round-trip form.
pub fn write_points_csv<W: std::io::Write>(
    w: W,
    names: &[&str],
    points: &[f64],
) -> std::io::Result<()> {
    write_rows_csv(w, names, points.chunks_exact(names.len().max(1)))
}

/// A header of `names`, then each row, values in Rust's shortest round-trip form.
pub(crate) fn write_rows_csv<'a, W: std::io::Write>(
    w: W,
    names: &[&str],
    rows: impl Iterator<Item = &'a [f64]>,
) -> std::io::Result<()> {
    use std::io::Write;
    let mut w = std::io::BufWriter::new(w);
    let header: Vec<String> = names.iter().map(|n| quote(n)).collect();
    writeln!(w, "{}", header.join(","))?;
    for row in rows {
        for (j, v) in row.iter().enumerate() {
            if j > 0 {
                w.write_all(b",")?;
            }
            write!(w, "{v:?}")?;
        }
        w.write_all(b"\n")?;
    }
    w.flush()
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

/// Reads a numeric table: a header row of column names (`column` says what a column is in
/// errors: "output", "factor"), then at most `max_rows` data rows (`rows_are` names them in the
/// error past that: "the 64 evaluations of the design"). An empty field or `NaN` is NaN (a
/// failed evaluation). Returns the names and each column's values in file order.
pub fn read_columns_csv<R: std::io::Read>(
    r: R,
    column: &str,
    max_rows: usize,
    rows_are: &str,
) -> Result<(Vec<String>, Vec<Vec<f64>>), SamplingError> {
    use std::io::BufRead;
    let mut lines = std::io::BufReader::new(r).lines();
    let header = match lines.next() {
        Some(h) => h?,
        None => {
            return Err(csv_err(
                1,
                None,
                format!("the file is empty; expected a header row of {column} names"),
            ))
        }
    };
    let names = header_fields(&header);
    if let Some(pos) = names.iter().position(|n| n.is_empty()) {
        return Err(csv_err(
            1,
            None,
            format!(
                "header field {} is empty; every {column} column needs a name",
                pos + 1
            ),
        ));
    }
    let mut columns: Vec<Vec<f64>> = vec![Vec::new(); names.len()];
    let mut rows = 0usize;
    for (i, line) in lines.enumerate() {
        let line_no = i + 2;
        let line = line?;
        if line.trim().is_empty() {
            continue;
        }
        rows += 1;
        if rows > max_rows {
            return Err(csv_err(
                line_no,
                None,
                format!("more data rows than {rows_are}"),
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
                    "{count} fields, but the header names {} {column}s",
                    names.len()
                ),
            ));
        }
    }
    Ok((names, columns))
}

fn csv_err(line: usize, column: Option<&str>, message: String) -> SamplingError {
    SamplingError::Csv {
        line,
        column: column.map(str::to_string),
        message,
    }
}

/// Reads model outputs for a design: a header row of output names, then one row per evaluation
/// in `order`, one column per output. An empty field or `NaN` marks a failed evaluation (NaN).
/// Returns the names and, per output, its values in canonical (SALib) order.
pub fn read_outputs_csv<R: std::io::Read>(
    r: R,
    layout: &Layout,
    order: RowOrder,
) -> Result<(Vec<String>, Vec<Vec<f64>>), SamplingError> {
    let expected = layout.evaluations();
    let (names, mut columns) = read_columns_csv(
        r,
        "output",
        expected,
        &format!("the {expected} evaluations of the design"),
    )?;
    let rows = columns.first().map_or(0, Vec::len);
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
