//! The benches' report helpers (`benches/common/report.rs`): markdown tables, the log-log
//! slope of Fig. 11, medians and dates. No GPU.

#[path = "../benches/common/report.rs"]
#[allow(dead_code)]
mod report;

use report::{log_log_slope, median, ms, ratio, utc_date, Table};

#[test]
fn table_aligns_names_left_and_numbers_right_and_escapes_bars() {
    let mut table = Table::new(&["scene", "ms", "x"]);
    assert!(table.is_empty());
    table.row(vec!["a|b".into(), "1.5".into(), "2".into()]);
    table.row(vec!["short".into()]);
    table.row(vec![
        "long".into(),
        "1".into(),
        "2".into(),
        "dropped".into(),
    ]);
    assert_eq!(table.len(), 3);
    assert_eq!(
        table.to_markdown(),
        "| scene | ms | x |\n|---|---:|---:|\n| a\\|b | 1.5 | 2 |\n| short |  |  |\n| long | 1 | 2 |\n"
    );
}

#[test]
fn slope_of_exact_powers_and_of_noisy_points() {
    let cubic: Vec<(f64, f64)> = [1.0, 2.0, 10.0, 1e4]
        .iter()
        .map(|&x: &f64| (x, 3.0 * x.powi(3)))
        .collect();
    assert!((log_log_slope(&cubic).unwrap() - 3.0).abs() < 1e-12);
    let flat = [(11e3, 5.0), (48e3, 5.0), (203e3, 5.0)];
    assert!(log_log_slope(&flat).unwrap().abs() < 1e-12);
    // Least squares through (0, 0), (1, 2), (2, 1) in log space: slope 0.5.
    let e = std::f64::consts::E;
    let points = [(1.0, 1.0), (e, e * e), (e * e, e)];
    assert!((log_log_slope(&points).unwrap() - 0.5).abs() < 1e-12);
}

#[test]
fn slope_needs_two_distinct_positive_sizes() {
    assert_eq!(log_log_slope(&[]), None);
    assert_eq!(log_log_slope(&[(10.0, 1.0)]), None);
    assert_eq!(log_log_slope(&[(10.0, 1.0), (10.0, 2.0)]), None);
    assert_eq!(log_log_slope(&[(10.0, 1.0), (20.0, 0.0)]), None);
    assert_eq!(log_log_slope(&[(10.0, 1.0), (20.0, f64::NAN)]), None);
}

#[test]
fn medians_and_cells() {
    assert_eq!(median(vec![3.0, 1.0, 2.0]), 2.0);
    assert_eq!(median(vec![4.0, 1.0, 3.0, 2.0]), 3.0);
    assert!(median(Vec::new()).is_nan());
    assert_eq!(ms(Some(12.345)), "12.3");
    assert_eq!(ms(None), "-");
    assert_eq!(ms(Some(f64::NAN)), "-");
    assert_eq!(ratio(3.0, 2.0), "1.50");
    assert_eq!(ratio(1.0, 0.0), "-");
}

#[test]
fn dates_in_utc() {
    assert_eq!(utc_date(0), "1970-01-01");
    assert_eq!(utc_date(951_782_400), "2000-02-29");
    assert_eq!(utc_date(951_868_799), "2000-02-29");
    assert_eq!(utc_date(951_868_800), "2000-03-01");
    assert_eq!(utc_date(1_767_225_599), "2025-12-31");
    assert_eq!(utc_date(1_798_675_200), "2026-12-31");
}
