//! An object: an object file's text, an OBJ or STL mesh, or a `--object`
//! description (the first byte chooses): an object, or an error with a message; never
//! a panic.
#![no_main]

#[path = "../../tests/common/inputs.rs"]
mod inputs;

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    inputs::object(data);
});
