//! A hand file's text (YAML or JSON), as `--hand FILE` reads it: a hand and its
//! kinematics, or an error with a message; never a panic.
#![no_main]

#[path = "../../tests/common/inputs.rs"]
mod inputs;

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    inputs::hand(&String::from_utf8_lossy(data));
});
