//! The Python package (python/): runs `scripts/setup-python.sh` (the venv with
//! numpy, pyarrow, Ray and pytest, and the extension built by maturin in release),
//! then the pytest suite `python/tests/` against this build's `graspkit` binary
//! (parity of every result with the command line's), a local Ray cluster of 2 CPUs
//! on loopback, and docs/python.md's walk-through.
//!
//! Fails (never skips) when the venv or the extension cannot be made, for example
//! without network on the first run.

use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

/// Bound of the set-up: the first run installs Ray's wheel and builds the
/// extension in release (about 4 min on this 2-core machine beside other builds);
/// later runs take seconds.
const SETUP_TIMEOUT: Duration = Duration::from_secs(1500);
/// Bound of the pytest run (under a minute idle).
const PYTEST_TIMEOUT: Duration = Duration::from_secs(600);

fn wait(mut child: Child, bound: Duration, what: &str) -> std::process::ExitStatus {
    let start = Instant::now();
    loop {
        if let Some(s) = child.try_wait().expect("waiting for a child") {
            eprintln!("{what}: {s} after {:.1} s", start.elapsed().as_secs_f64());
            return s;
        }
        if start.elapsed() > bound {
            let _ = child.kill();
            let _ = child.wait();
            panic!("{what} did not finish within {bound:?}");
        }
        std::thread::sleep(Duration::from_millis(100));
    }
}

#[test]
fn python_suite() {
    let setup = Command::new("bash")
        .arg(Path::new(ROOT).join("scripts/setup-python.sh"))
        .stdin(Stdio::null())
        .spawn()
        .expect("cannot run scripts/setup-python.sh");
    let status = wait(setup, SETUP_TIMEOUT, "scripts/setup-python.sh");
    assert!(
        status.success(),
        "scripts/setup-python.sh failed ({status}): the Python tests cannot run. It needs \
         PyPI (numpy, pyarrow, ray, pytest, maturin), python3 with venv and the Rust toolchain."
    );
    let python = Path::new(ROOT).join(".venv/bin/python");
    let pytest = Command::new(&python)
        .args([
            "-m",
            "pytest",
            "-q",
            "-p",
            "no:cacheprovider",
            "python/tests",
        ])
        .current_dir(ROOT)
        .env("GRASPKIT_BIN", env!("CARGO_BIN_EXE_graspkit"))
        // Ray: no usage reports, nothing but loopback.
        .env("RAY_USAGE_STATS_ENABLED", "0")
        .env("RAY_ENABLE_UV_RUN_RUNTIME_ENV", "0")
        .stdin(Stdio::null())
        .spawn()
        .expect("cannot start pytest in .venv");
    let status = wait(pytest, PYTEST_TIMEOUT, "Python suite");
    assert!(
        status.success(),
        "Python suite failed: {status} (pytest output above)"
    );
}
