//! `rigblend convert` as a subprocess: single conversions, batch mode, bad input.

use std::io::Write;
use std::process::{Command, Output, Stdio};

fn rigblend(args: &[&str], stdin: Option<&str>) -> Output {
    let mut child = Command::new(env!("CARGO_BIN_EXE_rigblend"))
        .arg("convert")
        .args(args)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawning rigblend");
    {
        let mut pipe = child.stdin.take().unwrap();
        if let Some(text) = stdin {
            pipe.write_all(text.as_bytes()).unwrap();
        }
    }
    child.wait_with_output().unwrap()
}

fn numbers(out: &Output) -> Vec<f32> {
    String::from_utf8_lossy(&out.stdout)
        .split_whitespace()
        .map(|s| s.parse().expect("a number"))
        .collect()
}

#[test]
fn quaternion_to_matrix_prints_row_major_numbers() {
    // 90° about Z: x → y.
    let h = core::f32::consts::FRAC_1_SQRT_2.to_string();
    let out = rigblend(
        &["--from", "quat", "--to", "matrix", &h, "0", "0", &h],
        None,
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let m = numbers(&out);
    let expected = [0.0, -1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0];
    assert_eq!(m.len(), 9);
    for (a, b) in m.iter().zip(expected) {
        assert!((a - b).abs() < 1e-6, "{m:?}");
    }
}

#[test]
fn negative_values_and_full_precision() {
    let out = rigblend(
        &[
            "--from",
            "axis-angle",
            "--to",
            "axis-angle",
            "-0.1",
            "-2e-3",
            "0.3",
        ],
        None,
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout);
    let v = numbers(&out);
    // Shortest round-trip text: reading it back gives the same f32 the library computed.
    let lib =
        rigblend::math::convert_named("axis-angle", "axis-angle", &[-0.1, -2e-3, 0.3]).unwrap();
    assert_eq!(v, lib, "{text}");
    assert_eq!(
        text.trim(),
        lib.iter().map(f32::to_string).collect::<Vec<_>>().join(" ")
    );
}

#[test]
fn canonical_quaternion_output() {
    let out = rigblend(
        &["--from", "quat", "--to", "quat", "-2", "0", "0", "0"],
        None,
    );
    assert_eq!(String::from_utf8_lossy(&out.stdout).trim(), "1 0 0 0");
}

#[test]
fn bad_single_conversions_exit_2_with_one_line() {
    let cases: &[(&[&str], &str)] = &[
        (
            &["--from", "quaternion", "--to", "matrix", "1", "0", "0", "0"],
            "unknown form 'quaternion'",
        ),
        (
            &["--from", "quat", "--to", "matrix", "1", "0", "0"],
            "takes 4 numbers, got 3",
        ),
        (
            &["--from", "quat", "--to", "matrix", "1", "nan", "0", "0"],
            "not finite",
        ),
        (
            &["--from", "quat", "--to", "matrix", "1", "x", "0", "0"],
            "value 1 ('x') is not a number",
        ),
        (
            &[
                "--from", "matrix", "--to", "quat", "1", "0", "0", "0", "1", "0", "0", "0", "-1",
            ],
            "not a rotation",
        ),
        (
            &[
                "--from",
                "euler:intrinsic:xxy",
                "--to",
                "quat",
                "0",
                "0",
                "0",
            ],
            "unknown Euler sequence",
        ),
        (
            &[
                "--from", "twist", "--to", "quat", "0", "0", "0", "1", "0", "0",
            ],
            "not zero",
        ),
        (&["--from", "quat", "1", "0", "0", "0"], "--from and --to"),
    ];
    for (args, needle) in cases {
        let out = rigblend(args, None);
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(err.trim().lines().count(), 1, "{args:?}: {err}");
        assert!(err.contains(needle), "{args:?}: {err}");
        assert!(out.stdout.is_empty(), "{args:?}");
    }
}

#[test]
fn batch_mode_converts_every_line() {
    let input = r#"{"from": "quat", "to": "axis-angle", "value": [1, 0, 0, 0]}

{"from": "euler:extrinsic:xyz", "to": "homogeneous", "value": [0, 0, 1.5707963267948966]}
{"from": "homogeneous", "to": "dual-quat", "value": [1,0,0,1, 0,1,0,2, 0,0,1,3, 0,0,0,1]}
"#;
    let out = rigblend(&[], Some(input));
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let lines: Vec<serde_json::Value> = String::from_utf8_lossy(&out.stdout)
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines.len(), 3, "blank line skipped");
    assert_eq!(lines[0]["value"], serde_json::json!([0.0, 0.0, 0.0]));
    let h: Vec<f64> = serde_json::from_value(lines[1]["value"].clone()).unwrap();
    assert_eq!(h.len(), 16);
    assert!(
        (h[1] + 1.0).abs() < 1e-6 && (h[4] - 1.0).abs() < 1e-6,
        "{h:?}"
    );
    let d: Vec<f64> = serde_json::from_value(lines[2]["value"].clone()).unwrap();
    assert_eq!(d, vec![1.0, 0.0, 0.0, 0.0, 0.0, 0.5, 1.0, 1.5]);
}

#[test]
fn batch_mode_reports_bad_lines_and_exits_2() {
    let input = "{\"from\": \"quat\", \"to\": \"matrix\", \"value\": [1, 0, 0, 0]}\n\
                 this is not json\n\
                 {\"from\": \"quat\", \"to\": \"matrix\", \"value\": [1, 0]}\n\
                 {\"from\": \"spin\", \"to\": \"matrix\", \"value\": [1]}\n\
                 {\"to\": \"matrix\", \"value\": [0, 0, 1]}\n";
    let out = rigblend(&[], Some(input));
    assert_eq!(out.status.code(), Some(2));
    let text = String::from_utf8_lossy(&out.stdout);
    let lines: Vec<serde_json::Value> = text
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines.len(), 5, "{text}");
    assert!(lines[0].get("value").is_some());
    for (i, needle) in [
        (1, "malformed JSON"),
        (2, "takes 4 numbers"),
        (3, "unknown form"),
        (4, "missing \\\"from\\\""),
    ] {
        let e = lines[i]["error"].to_string();
        assert!(e.contains(needle), "line {i}: {e}");
    }
}

#[test]
fn batch_mode_uses_from_and_to_flags_as_defaults() {
    let out = rigblend(
        &["--from", "axis-angle", "--to", "quat"],
        Some("{\"value\": [0, 0, 0]}\n"),
    );
    assert!(out.status.success());
    assert_eq!(
        String::from_utf8_lossy(&out.stdout).trim(),
        r#"{"value":[1.0,0.0,0.0,0.0]}"#
    );
}
