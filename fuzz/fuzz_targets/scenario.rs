//! A scenario's JSON text, as `graspkit analyze` and `optimize` read it: an answer
//! whose numbers are all finite, or an error with a message; never a panic.
#![no_main]

#[path = "../../tests/common/inputs.rs"]
mod inputs;

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    inputs::scenario(&String::from_utf8_lossy(data));
});
