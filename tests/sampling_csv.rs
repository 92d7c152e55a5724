//! CSV export of designs and import of outputs, in SALib and block order.

use flexsa::sampling::{
    read_outputs_csv, saltelli, Block, Factor, FactorSpace, Layout, RowOrder, SaltelliOptions,
};

fn design() -> flexsa::sampling::SaltelliDesign {
    let space = FactorSpace::new(vec![
        Factor::uniform("a", 0.0, 1.0),
        Factor::uniform("b", -3.0, 7.0),
    ])
    .unwrap();
    saltelli(
        &space,
        &SaltelliOptions {
            base_samples: 8,
            scramble: true,
            seed: 5,
            ..Default::default()
        },
    )
    .unwrap()
}

fn parse(text: &str) -> (String, Vec<Vec<f64>>) {
    let mut lines = text.lines();
    let header = lines.next().unwrap().to_string();
    (
        header,
        lines
            .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
            .collect(),
    )
}

/// Truth: the row order definitions. SALib order is the canonical order; block order lists all
/// A rows, then B, AB_1.., BA_1..; values round-trip bit for bit.
#[test]
fn export_in_both_orders() {
    let d = design();
    let l = d.layout();
    let mut salib = Vec::new();
    d.write_csv(&mut salib, &["a", "b"], RowOrder::Salib)
        .unwrap();
    let (header, rows) = parse(std::str::from_utf8(&salib).unwrap());
    assert_eq!(header, "a,b");
    assert_eq!(rows.len(), l.evaluations());
    for (k, row) in rows.iter().enumerate() {
        assert_eq!(row.as_slice(), d.point(k));
    }
    let mut blocks = Vec::new();
    d.write_csv(&mut blocks, &["a", "b"], RowOrder::Blocks)
        .unwrap();
    let (_, rows) = parse(std::str::from_utf8(&blocks).unwrap());
    let n = l.base_samples;
    let order = [
        Block::A,
        Block::B,
        Block::AB(0),
        Block::AB(1),
        Block::BA(0),
        Block::BA(1),
    ];
    for (b, block) in order.iter().enumerate() {
        for r in 0..n {
            assert_eq!(
                rows[b * n + r].as_slice(),
                d.point(r * l.rows_per_base() + l.offset(*block))
            );
        }
    }
    assert!(d.write_csv(Vec::new(), &["a"], RowOrder::Salib).is_err());
}

/// Outputs written in block order come back in canonical order; empty fields and NaN are failures.
#[test]
fn import_reorders_and_marks_failures() {
    let l = Layout {
        base_samples: 4,
        dim: 1,
        second_order: false,
    };
    let canonical: Vec<f64> = (0..l.evaluations()).map(|k| k as f64).collect();
    let mut text = String::from("\"power, \"\"W\"\"\"\n");
    for k in l.canonical_indices(RowOrder::Blocks) {
        text.push_str(&format!("{}\n", canonical[k]));
    }
    let (names, cols) = read_outputs_csv(text.as_bytes(), &l, RowOrder::Blocks).unwrap();
    assert_eq!(names, ["power, \"W\""]);
    assert_eq!(cols[0], canonical);

    let two = "y1, \"y2\"\n1,2\n,NaN\n3,4\n5,6\n7,8\n9,10\n\n";
    let l = Layout {
        base_samples: 2,
        dim: 1,
        second_order: false,
    };
    let (names, cols) = read_outputs_csv(two.as_bytes(), &l, RowOrder::Salib).unwrap();
    assert_eq!(names, ["y1", "y2"]);
    assert!(cols[0][1].is_nan() && cols[1][1].is_nan());
    assert_eq!(cols[1][5], 10.0);
}

#[test]
fn import_errors_name_line_and_column() {
    let l = Layout {
        base_samples: 2,
        dim: 1,
        second_order: false,
    };
    let err = |text: &str| {
        read_outputs_csv(text.as_bytes(), &l, RowOrder::Salib)
            .unwrap_err()
            .to_string()
    };
    let e = err("y\n1\n2\nabc\n4\n5\n6\n");
    assert!(
        e.contains("line 4") && e.contains("column `y`") && e.contains("`abc` is not a number"),
        "{e}"
    );
    let e = err("y,z\n1,2\n3\n");
    assert!(
        e.contains("line 3") && e.contains("1 fields") && e.contains("2 outputs"),
        "{e}"
    );
    let e = err("y\n1\n2\n3\n");
    assert!(
        e.contains("3 data rows") && e.contains("6 evaluations"),
        "{e}"
    );
    let e = err("y\n1\n2\n3\n4\n5\n6\n7\n");
    assert!(e.contains("line 8") && e.contains("more data rows"), "{e}");
    assert!(err("").contains("empty"));
    assert!(err("y,\n1,2\n").contains("header field 2 is empty"));
}
