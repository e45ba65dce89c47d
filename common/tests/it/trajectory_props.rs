//! Property tests of the `trajectory.csv` reader (`hil identify RUN/trajectory.csv`):
//! `read_csv` never panics on any text and names the line it refuses; any rows written by
//! `write_csv` (every f64 bit pattern: NaN, ±∞, subnormals, −0) read back bit for bit (a
//! NaN as a NaN); a written file cut or edited anywhere is read or refused, never a panic.

use hil_common::trajectory::{HEADER, TrajectoryRow, read_csv, write_csv};
use proptest::prelude::*;

fn float() -> impl Strategy<Value = f64> {
    prop_oneof![
        4 => -10.0f64..10.0,
        2 => any::<f64>(),
        1 => prop::sample::select(vec![
            0.0, -0.0, f64::NAN, -f64::NAN, f64::INFINITY, f64::NEG_INFINITY, f64::MIN_POSITIVE,
            5e-324, -5e-324, f64::MAX, f64::MIN, 1e-310,
        ]),
        1 => any::<u64>().prop_map(f64::from_bits),
    ]
}

fn row() -> impl Strategy<Value = TrajectoryRow> {
    (float(), float(), float(), float(), float()).prop_map(|(t, y_r, y, u, du)| TrajectoryRow {
        t,
        y_r,
        y,
        u,
        du,
    })
}

fn written(rows: &[TrajectoryRow]) -> String {
    let mut out = Vec::new();
    write_csv(&mut out, rows).expect("writing to memory");
    String::from_utf8(out).expect("the writer writes UTF-8")
}

/// The same value, a NaN standing for any NaN (the text has no payload or sign for it).
fn same(a: f64, b: f64) -> bool {
    (a.is_nan() && b.is_nan()) || a.to_bits() == b.to_bits()
}

fn check(text: &str) {
    match read_csv(text) {
        Ok(rows) => {
            // Whatever was accepted writes back to a file that reads the same.
            let again = read_csv(&written(&rows)).expect("a written trajectory is read");
            assert_eq!(again.len(), rows.len());
        }
        Err(e) => assert!(e.starts_with("line "), "the error names the line: {e}"),
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn any_rows_round_trip_bit_for_bit(rows in prop::collection::vec(row(), 0..64)) {
        let back = read_csv(&written(&rows)).expect("a written trajectory is read");
        prop_assert_eq!(back.len(), rows.len());
        for (a, b) in rows.iter().zip(&back) {
            for (x, y) in [(a.t, b.t), (a.y_r, b.y_r), (a.y, b.y), (a.u, b.u), (a.du, b.du)] {
                prop_assert!(same(x, y), "{:?} read back as {:?}", x, y);
            }
        }
    }

    #[test]
    fn arbitrary_text_never_panics(text in any::<String>()) {
        check(&text);
        check(&format!("{HEADER}\n{text}"));
    }

    #[test]
    fn csv_like_text_never_panics(
        body in "(([0-9eE.+-]{0,8}|nan|inf|-inf|NaN|infinity)(,([0-9eE.+-]{0,8}|nan|inf)){0,6}\r?\n){0,20}"
    ) {
        check(&format!("{HEADER}\n{body}"));
    }

    #[test]
    fn a_written_file_cut_or_edited_anywhere_never_panics(
        rows in prop::collection::vec(row(), 1..16),
        cut in any::<prop::sample::Index>(),
        edits in prop::collection::vec((any::<prop::sample::Index>(), any::<char>()), 0..4),
    ) {
        let mut chars: Vec<char> = written(&rows).chars().collect();
        chars.truncate(cut.index(chars.len() + 1));
        for (at, c) in edits {
            if !chars.is_empty() {
                let k = at.index(chars.len());
                chars[k] = c;
            }
        }
        check(&chars.into_iter().collect::<String>());
    }
}
