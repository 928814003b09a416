//! `rigblend convert`: converts rotations and rigid motions between formalisms.
//!
//! Single conversion: `rigblend convert --from quat --to matrix 1 0 0 0` prints the numbers
//! of the result on one line, separated by spaces, each the shortest text that reads back as
//! the same f32.
//!
//! Batch mode (no values): reads JSON lines `{"from": FORM, "to": FORM, "value": [...]}` on
//! stdin and writes one line per non-blank input line, `{"value": [...]}` or
//! `{"error": "..."}`. `--from`/`--to`, if given, stand in for lines that omit them. Exit
//! status 0 when every line converted, 2 otherwise.

use std::io::{BufRead, BufWriter, Write};
use std::process::ExitCode;

use anyhow::{anyhow, bail, Context};
use serde::{Deserialize, Serialize};

use rigblend::math::convert_named;

/// Arguments of `rigblend convert`.
#[derive(clap::Args)]
pub struct ConvertArgs {
    /// Input form: matrix, quat, axis-angle, euler:intrinsic:ABC, euler:extrinsic:ABC,
    /// homogeneous, twist, dual-quat, euler-position:intrinsic:ABC,
    /// euler-position:extrinsic:ABC.
    #[arg(long, value_name = "FORM")]
    pub from: Option<String>,
    /// Output form (same names as --from).
    #[arg(long, value_name = "FORM")]
    pub to: Option<String>,
    /// The input numbers in the form's order (matrices row-major, quaternions w x y z),
    /// after --from and --to; negative numbers need no quoting. Without any, JSON lines are
    /// read from stdin.
    #[arg(value_name = "VALUE", allow_hyphen_values = true)]
    pub values: Vec<String>,
}

/// One batch input line.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct BatchLine {
    from: Option<String>,
    to: Option<String>,
    value: Vec<f64>,
}

/// Runs the subcommand.
pub fn run(args: ConvertArgs) -> anyhow::Result<ExitCode> {
    // Values may start with '-', so anything after the first value is a value; an option
    // there is a mistake worth naming.
    if let Some(option) = args.values.iter().find(|v| v.starts_with("--")) {
        bail!("options must come before the values: found '{option}' among the values");
    }
    if args.values.is_empty() {
        return run_batch(args.from.as_deref(), args.to.as_deref());
    }
    let (Some(from), Some(to)) = (args.from.as_deref(), args.to.as_deref()) else {
        bail!("--from and --to are both required when values are given");
    };
    let values = args
        .values
        .iter()
        .enumerate()
        .map(|(i, text)| {
            text.trim()
                .parse::<f64>()
                .map_err(|_| anyhow!("value {i} ('{text}') is not a number"))
        })
        .collect::<anyhow::Result<Vec<f64>>>()?;
    let out = convert_named(from, to, &values)?;
    let text: Vec<String> = out.iter().map(f32::to_string).collect();
    let mut stdout = std::io::stdout().lock();
    writeln!(stdout, "{}", text.join(" ")).context("writing stdout")?;
    Ok(ExitCode::SUCCESS)
}

/// One batch output line: `{"value": [...]}` or `{"error": "..."}`. Serialised straight from
/// f32 so the numbers are the shortest text that reads back as the same f32.
#[derive(Serialize)]
#[serde(rename_all = "lowercase")]
enum BatchReply {
    Value(Vec<f32>),
    Error(String),
}

/// Converts one batch line; the error is the text of the `"error"` field.
fn convert_line(line: &str, from: Option<&str>, to: Option<&str>) -> Result<Vec<f32>, String> {
    let input: BatchLine =
        serde_json::from_str(line).map_err(|e| format!("malformed JSON line: {e}"))?;
    let from = input
        .from
        .as_deref()
        .or(from)
        .ok_or("missing \"from\" (and no --from)")?;
    let to = input
        .to
        .as_deref()
        .or(to)
        .ok_or("missing \"to\" (and no --to)")?;
    convert_named(from, to, &input.value).map_err(|e| e.to_string())
}

fn run_batch(from: Option<&str>, to: Option<&str>) -> anyhow::Result<ExitCode> {
    let stdin = std::io::stdin().lock();
    let mut out = BufWriter::new(std::io::stdout().lock());
    let mut all_ok = true;
    for (number, line) in stdin.lines().enumerate() {
        let line = line.with_context(|| format!("reading stdin line {}", number + 1))?;
        if line.trim().is_empty() {
            continue;
        }
        let reply = match convert_line(&line, from, to) {
            Ok(value) => BatchReply::Value(value),
            Err(error) => {
                all_ok = false;
                BatchReply::Error(format!("line {}: {error}", number + 1))
            }
        };
        let text = serde_json::to_string(&reply).context("encoding a reply")?;
        writeln!(out, "{text}").context("writing stdout")?;
    }
    out.flush().context("writing stdout")?;
    Ok(if all_ok {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(2)
    })
}
