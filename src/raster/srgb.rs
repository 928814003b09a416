//! The sRGB transfer tables shared by both render paths.
//!
//! Both tables are computed in f64 from the exact sRGB transfer functions and then rounded
//! once, so the CPU path and the GPU path (which receives them as uploaded buffers) use
//! bit-identical values instead of evaluating `powf` in their own precision. Each is
//! computed once per process ([`decode_lut`], [`encode_lut`]) and shared by every renderer.

use std::sync::OnceLock;

/// Number of entries of the encode table: 12-bit linear input (`L >> 4` of a 16-bit value).
pub const ENCODE_TABLE_LEN: usize = 4096;

/// The sRGB decode function (sRGB-encoded `s ∈ [0, 1]` to linear), in f64.
#[must_use]
pub fn decode(s: f64) -> f64 {
    if s <= 0.04045 {
        s / 12.92
    } else {
        ((s + 0.055) / 1.055).powf(2.4)
    }
}

/// The sRGB encode function (linear `c ∈ [0, 1]` to sRGB-encoded), in f64.
#[must_use]
pub fn encode(c: f64) -> f64 {
    if c <= 0.003_130_8 {
        12.92 * c
    } else {
        1.055 * c.powf(1.0 / 2.4) - 0.055
    }
}

/// `SRGB_DECODE[b] = decode(b / 255)`, computed in f64 and rounded to f32: the linear value
/// of every 8-bit sRGB texel byte. Computed once per process (a copy of [`decode_lut`]).
#[must_use]
pub fn decode_table() -> [f32; 256] {
    *decode_lut()
}

/// `SRGB_ENCODE[i] = floor(255 * encode(i / 4095) + 0.5)` for `i ∈ 0..4096`: the 8-bit sRGB
/// output of a 12-bit linear value. Always [`ENCODE_TABLE_LEN`] entries. Computed once per
/// process (a copy of [`encode_lut`]).
#[must_use]
pub fn encode_table() -> Vec<u8> {
    encode_lut().to_vec()
}

/// The decode table of [`decode_table`], computed on first use and kept for the process
/// (every renderer and frame shares it: each entry is a `powf` in f64).
#[must_use]
pub fn decode_lut() -> &'static [f32; 256] {
    static TABLE: OnceLock<[f32; 256]> = OnceLock::new();
    TABLE.get_or_init(compute_decode_table)
}

/// The encode table of [`encode_table`], computed on first use and kept for the process.
#[must_use]
pub fn encode_lut() -> &'static [u8; ENCODE_TABLE_LEN] {
    static TABLE: OnceLock<[u8; ENCODE_TABLE_LEN]> = OnceLock::new();
    TABLE.get_or_init(compute_encode_table)
}

fn compute_decode_table() -> [f32; 256] {
    let mut table = [0.0f32; 256];
    for (byte, entry) in table.iter_mut().enumerate() {
        *entry = decode(byte as f64 / 255.0) as f32;
    }
    table
}

fn compute_encode_table() -> [u8; ENCODE_TABLE_LEN] {
    let mut table = [0u8; ENCODE_TABLE_LEN];
    for (i, entry) in table.iter_mut().enumerate() {
        let srgb = encode(i as f64 / (ENCODE_TABLE_LEN - 1) as f64);
        // The argument is within [0, 255.5], so the cast never saturates.
        *entry = (255.0 * srgb + 0.5).floor() as u8;
    }
    table
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn decode_table_known_values_and_monotone() {
        let table = decode_table();
        assert_eq!(table[0], 0.0);
        assert_eq!(table[255], 1.0);
        // 10/255 = 0.0392 is below the 0.04045 knee: linear segment.
        assert_eq!(table[10], (10.0f64 / 255.0 / 12.92) as f32);
        // sRGB 188 is close to linear 0.5 (0.50289 by the exact formula).
        assert!((table[188] - 0.502_886).abs() < 1e-5, "got {}", table[188]);
        assert!(
            table.windows(2).all(|w| w[0] < w[1]),
            "decode table must be strictly increasing"
        );
    }

    #[test]
    fn encode_table_known_values_and_monotone() {
        let table = encode_table();
        assert_eq!(table.len(), ENCODE_TABLE_LEN);
        assert_eq!(table[0], 0);
        assert_eq!(table[4095], 255);
        // Linear 0.5 (index 2047.5) encodes to sRGB 188.
        assert_eq!(table[2048], 188);
        assert!(
            table.windows(2).all(|w| w[0] <= w[1]),
            "encode table must be non-decreasing"
        );
    }

    #[test]
    fn tables_are_computed_once_and_equal_a_fresh_computation() {
        // The kept tables are the same memory on every call, with the values a fresh
        // computation gives (and the by-value copies equal them).
        assert!(std::ptr::eq(decode_lut(), decode_lut()));
        assert!(std::ptr::eq(encode_lut(), encode_lut()));
        let fresh_decode = compute_decode_table();
        let fresh_encode = compute_encode_table();
        assert_eq!(
            decode_lut().map(f32::to_bits),
            fresh_decode.map(f32::to_bits)
        );
        assert_eq!(encode_lut(), &fresh_encode);
        assert_eq!(
            decode_table().map(f32::to_bits),
            fresh_decode.map(f32::to_bits)
        );
        assert_eq!(encode_table(), fresh_encode.to_vec());
    }

    #[test]
    fn tables_round_trip_every_byte() {
        // Decoding a byte and encoding it back through the 12-bit table returns the byte
        // for every level from 18 up; below, where sRGB is steeper than 4096 linear steps
        // resolve and `>> 4` truncates, it may come back one lower (3, 7, 8, 11 and 17 do).
        let decode = decode_table();
        let encode = encode_table();
        for byte in 0..=255u8 {
            let linear16 = (decode[byte as usize] as f64 * 65535.0 + 0.5).floor() as usize;
            let back = encode[linear16 >> 4];
            if byte >= 18 {
                assert_eq!(back, byte, "byte {byte}");
            } else {
                assert!(
                    back == byte || back + 1 == byte,
                    "byte {byte} came back {back}"
                );
            }
        }
    }
}
