//! `rigblend convert` batch lines: each line a JSON object `{"from", "to", "value"}` (as the
//! CLI reads them) or, failing that, `FROM TO numbers…` in words, through
//! `rigblend::math::convert_named`.
#![no_main]

use libfuzzer_sys::fuzz_target;
use rigblend::math::convert_named;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    for line in text.lines() {
        if let Ok(value) = serde_json::from_str::<serde_json::Value>(line) {
            let from = value.get("from").and_then(|v| v.as_str()).unwrap_or("quat");
            let to = value.get("to").and_then(|v| v.as_str()).unwrap_or("matrix");
            let numbers: Vec<f64> = value
                .get("value")
                .and_then(|v| v.as_array())
                .map(|a| a.iter().filter_map(serde_json::Value::as_f64).collect())
                .unwrap_or_default();
            let _ = convert_named(from, to, &numbers);
        } else {
            let mut words = line.split_whitespace();
            let (Some(from), Some(to)) = (words.next(), words.next()) else {
                continue;
            };
            let numbers: Vec<f64> = words.filter_map(|w| w.parse().ok()).collect();
            let _ = convert_named(from, to, &numbers);
        }
    }
});
