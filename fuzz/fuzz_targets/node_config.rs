//! A node configuration's YAML text, as `graspkit node --config` and `replay
//! --config` read it: a pipeline, or an error with a message; never a panic.
#![no_main]

#[path = "../../tests/common/inputs.rs"]
mod inputs;

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    inputs::node_config(&String::from_utf8_lossy(data));
});
