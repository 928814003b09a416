//! One source for what Rust and WGSL share: uniform and storage struct layouts and
//! constants are written once here in Rust, and the WGSL declarations are generated from
//! them and prepended to the shader text when the pipelines are built, so the two cannot
//! drift.
//!
//! `wgsl_struct!` declares a `#[repr(C)]` Pod struct together with its WGSL twin (each
//! field's WGSL type follows from its Rust type through [`WgslType`]); the tests check every
//! field's offset against WGSL's layout rules. [`WgslConstants`] writes `const`
//! declarations from Rust values.

use std::fmt::Write as _;

/// One field of a generated struct: name, WGSL type, Rust offset and size in bytes.
#[derive(Clone, Copy, Debug)]
pub(crate) struct WgslField {
    pub(crate) name: &'static str,
    pub(crate) wgsl_type: &'static str,
    /// Read by the layout test.
    #[cfg_attr(not(test), allow(dead_code))]
    pub(crate) rust_offset: usize,
    /// Read by the layout test.
    #[cfg_attr(not(test), allow(dead_code))]
    pub(crate) rust_size: usize,
}

/// A Rust type that a generated struct may hold, with the WGSL type of the same layout.
pub(crate) trait WgslType {
    /// The WGSL spelling.
    const WGSL: &'static str;
}

impl WgslType for u32 {
    const WGSL: &'static str = "u32";
}
impl WgslType for f32 {
    const WGSL: &'static str = "f32";
}
impl WgslType for [u32; 4] {
    const WGSL: &'static str = "vec4<u32>";
}
impl WgslType for [f32; 4] {
    const WGSL: &'static str = "vec4<f32>";
}
/// Column-major 4×4 matrices (`glam::Mat4::to_cols_array`).
impl WgslType for [f32; 16] {
    const WGSL: &'static str = "mat4x4<f32>";
}

/// Declares a `#[repr(C)]`, `bytemuck::Pod` struct and its WGSL twin from one field list;
/// each field's WGSL type follows from its Rust type ([`WgslType`]). The struct gets
/// `wgsl()` (the declaration) and `FIELDS` (for the layout test).
macro_rules! wgsl_struct {
    (
        $(#[$meta:meta])*
        struct $rust:ident as $wgsl:ident {
            $($(#[$field_meta:meta])* $field:ident : $rty:ty),* $(,)?
        }
    ) => {
        $(#[$meta])*
        #[repr(C)]
        #[derive(Clone, Copy, Debug, Default, bytemuck::Pod, bytemuck::Zeroable)]
        pub(crate) struct $rust {
            $($(#[$field_meta])* pub(crate) $field: $rty),*
        }

        impl $rust {
            /// Every field with its WGSL type and Rust offset.
            pub(crate) const FIELDS: &'static [$crate::gpu::wgsl::WgslField] = &[$(
                $crate::gpu::wgsl::WgslField {
                    name: stringify!($field),
                    wgsl_type: <$rty as $crate::gpu::wgsl::WgslType>::WGSL,
                    rust_offset: std::mem::offset_of!($rust, $field),
                    rust_size: std::mem::size_of::<$rty>(),
                }
            ),*];

            /// The WGSL declaration of this struct.
            pub(crate) fn wgsl() -> String {
                $crate::gpu::wgsl::declare(stringify!($wgsl), Self::FIELDS)
            }
        }
    };
}
pub(crate) use wgsl_struct;

/// `struct NAME { field: type, … }` in WGSL.
pub(crate) fn declare(name: &str, fields: &[WgslField]) -> String {
    let mut text = format!("struct {name} {{\n");
    for f in fields {
        let _ = writeln!(text, "    {}: {},", f.name, f.wgsl_type);
    }
    text.push_str("}\n");
    text
}

/// WGSL `const` declarations written from Rust values.
#[derive(Default)]
pub(crate) struct WgslConstants {
    text: String,
}

impl WgslConstants {
    /// `const NAME: u32 = VALUEu;`
    pub(crate) fn u32(mut self, name: &str, value: u32) -> Self {
        let _ = writeln!(self.text, "const {name}: u32 = {value}u;");
        self
    }

    /// `const NAME: i32 = VALUEi;`
    pub(crate) fn i32(mut self, name: &str, value: i32) -> Self {
        let _ = writeln!(self.text, "const {name}: i32 = {value}i;");
        self
    }

    /// `const NAME: i64 = VALUEli;`
    pub(crate) fn i64(mut self, name: &str, value: i64) -> Self {
        let _ = writeln!(self.text, "const {name}: i64 = {value}li;");
        self
    }

    /// `const NAME: f32 = VALUE;` written with enough digits to round-trip.
    pub(crate) fn f32(mut self, name: &str, value: f32) -> Self {
        let _ = writeln!(self.text, "const {name}: f32 = {value:?};");
        self
    }

    /// The declarations.
    pub(crate) fn finish(self) -> String {
        self.text
    }
}

/// Size and alignment of the WGSL types the generated structs use (WGSL's "memory layout"
/// rules for host-shareable types).
#[cfg(test)]
pub(crate) fn wgsl_size_align(wgsl_type: &str) -> (usize, usize) {
    match wgsl_type {
        "u32" | "i32" | "f32" => (4, 4),
        "vec2<u32>" | "vec2<f32>" => (8, 8),
        "vec4<u32>" | "vec4<f32>" | "vec4<i32>" => (16, 16),
        "mat4x4<f32>" => (64, 16),
        other => panic!("wgsl_size_align: add {other}"),
    }
}

/// Checks a generated struct's Rust layout against WGSL's: each field at the offset WGSL
/// gives it, with the same size, and the same total size.
#[cfg(test)]
pub(crate) fn assert_layout_matches(name: &str, fields: &[WgslField], rust_size: usize) {
    let mut offset = 0usize;
    let mut align = 1usize;
    for f in fields {
        let (size, a) = wgsl_size_align(f.wgsl_type);
        offset = offset.next_multiple_of(a);
        align = align.max(a);
        assert_eq!(
            (f.rust_offset, f.rust_size),
            (offset, size),
            "{name}.{}: Rust offset/size vs WGSL",
            f.name
        );
        offset += size;
    }
    assert_eq!(
        rust_size,
        offset.next_multiple_of(align),
        "{name}: total size"
    );
}

/// The WGSL functions of `source` with the comment tag each carries on the line before it
/// (`// mirrors: rust::path` or `// gpu only: why`), in order. Used by the mirror tests.
#[cfg(test)]
pub(crate) fn tagged_functions(source: &str) -> Vec<(String, String)> {
    let lines: Vec<&str> = source.lines().collect();
    let mut out = Vec::new();
    for (k, line) in lines.iter().enumerate() {
        let Some(rest) = line.strip_prefix("fn ") else {
            continue;
        };
        let name = rest.split('(').next().unwrap_or("").trim().to_owned();
        // The tag is the last comment line of the block above the function (attributes such
        // as `@compute` may stand between).
        let mut tag = String::new();
        for above in lines[..k].iter().rev() {
            let above = above.trim();
            if above.starts_with('@') {
                continue;
            }
            if let Some(t) = above
                .strip_prefix("// mirrors:")
                .map(|t| format!("mirrors:{}", t.trim()))
                .or_else(|| {
                    above
                        .strip_prefix("// gpu only:")
                        .map(|_| "gpu only".to_owned())
                })
            {
                tag = t;
                break;
            }
            if !above.starts_with("//") {
                break;
            }
        }
        out.push((name, tag));
    }
    out
}
