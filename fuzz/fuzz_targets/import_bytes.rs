//! Import from bytes (GLB or JSON, no external files): `Ok` or a typed error, never a
//! panic, under the default load budgets.
#![no_main]

use libfuzzer_sys::fuzz_target;
use rigblend::import::{self, LoadOptions};

fuzz_target!(|data: &[u8]| {
    let _ = import::load_slice_with_options(data, None, &LoadOptions::default());
});
