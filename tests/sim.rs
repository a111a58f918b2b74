//! The planner checked in MuJoCo, an independent physics simulator: runs
//! `scripts/setup-sim.sh` (MuJoCo's Python bindings in .venv), plans grasps of a
//! 50 mm cube, a 40 mm sphere and a cylinder with the three-fingered URDF hand
//! (`graspkit plan`, this build), and runs `scripts/sim_check.py check` on the
//! plans: MuJoCo's collision detection (mj_forward, contact `dist`) must find no
//! kept grasp with the palm or a link inside the object, or two fingers
//! overlapping, beyond the planner's tolerance plus 0.1 mm, and every grasp
//! dropped for the palm or a crossing must penetrate there; the same check
//! fails on a plan made without the hand's solids.
//!
//! Fails (never skips) when the venv cannot be made, for example without
//! network on the first run.

use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

/// The first run downloads MuJoCo's wheel (about 7 MB); later runs take a second.
const SETUP_TIMEOUT: Duration = Duration::from_secs(600);
/// Bound of the plans and the check (about 20 s on this machine in a debug build).
const RUN_TIMEOUT: Duration = Duration::from_secs(180);

fn wait(mut child: Child, bound: Duration, what: &str) -> std::process::Output {
    let start = Instant::now();
    loop {
        if child.try_wait().expect("waiting for a child").is_some() {
            let out = child.wait_with_output().expect("collecting output");
            eprintln!(
                "{what}: {} after {:.1} s",
                out.status,
                start.elapsed().as_secs_f64()
            );
            return out;
        }
        if start.elapsed() > bound {
            let _ = child.kill();
            let _ = child.wait();
            panic!("{what} did not finish within {bound:?}");
        }
        std::thread::sleep(Duration::from_millis(50));
    }
}

#[test]
fn planned_grasps_are_clear_in_mujoco() {
    let setup = Command::new("bash")
        .arg(Path::new(ROOT).join("scripts/setup-sim.sh"))
        .stdin(Stdio::null())
        .spawn()
        .expect("cannot run scripts/setup-sim.sh");
    let out = wait(setup, SETUP_TIMEOUT, "scripts/setup-sim.sh");
    assert!(
        out.status.success(),
        "scripts/setup-sim.sh failed ({}): it needs PyPI (mujoco, numpy) and python3 with venv",
        out.status
    );
    let start = Instant::now();
    let dir = std::env::temp_dir().join(format!("graspkit-sim-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let hand = Path::new(ROOT).join("config/hands/three_fingered_urdf.yaml");
    let mut plans = Vec::new();
    for (name, object, samples) in [
        ("cube", "box:0.05,0.05,0.05", 40),
        ("sphere", "sphere:0.02", 30),
        ("cylinder", "cylinder:0.02,0.08", 40),
    ] {
        let path = dir.join(format!("{name}.json"));
        let child = Command::new(env!("CARGO_BIN_EXE_graspkit"))
            .args(["plan", "--hand"])
            .arg(&hand)
            .args(["--object", object, "--samples", &samples.to_string()])
            .args(["--seed", "7", "--out"])
            .arg(&path)
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let out = wait(child, RUN_TIMEOUT, &format!("graspkit plan {name}"));
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        plans.push(path);
    }
    let child = Command::new(Path::new(ROOT).join(".venv/bin/python"))
        .arg(Path::new(ROOT).join("scripts/sim_check.py"))
        .arg("check")
        .arg(Path::new(ROOT).join("config/hands/three_fingered.urdf"))
        .args(&plans)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("cannot start .venv/bin/python");
    let out = wait(child, RUN_TIMEOUT, "scripts/sim_check.py check");
    let stdout = String::from_utf8_lossy(&out.stdout);
    eprintln!("{stdout}{}", String::from_utf8_lossy(&out.stderr));
    assert!(
        out.status.success(),
        "MuJoCo disagrees with the planner (above)"
    );
    // The check saw grasps of every object (a kept grasp is where MuJoCo can
    // disagree; with the links' own collision shapes in the approach and the
    // closing, these plans drop none for the palm or a crossing).
    let totals: serde_json::Value =
        serde_json::from_str(stdout.lines().last().expect("a summary line")).unwrap();
    assert_eq!(
        totals["kept"].as_u64().unwrap()
            + totals["palm"].as_u64().unwrap()
            + totals["crossing"].as_u64().unwrap(),
        110,
        "{totals}"
    );
    assert!(totals["kept"].as_u64().unwrap() > 0, "{totals}");
    for object in ["cube", "sphere", "cylinder"] {
        assert!(stdout.contains(&format!("{object}.json: ")), "{stdout}");
    }
    // The check can fail: the hand without solids (the URDF's `<collision>`
    // elements removed for the planner, no palm hull) puts its palm inside the
    // cube, and MuJoCo, colliding the full URDF, says so.
    let urdf =
        std::fs::read_to_string(Path::new(ROOT).join("config/hands/three_fingered.urdf")).unwrap();
    let mut bare = String::new();
    let mut rest = urdf.as_str();
    while let Some(i) = rest.find("<collision>") {
        bare.push_str(&rest[..i]);
        let end = rest[i..].find("</collision>").expect("closed element") + i;
        rest = &rest[end + "</collision>".len()..];
    }
    bare.push_str(rest);
    assert!(!bare.contains("<collision>") && bare.len() < urdf.len());
    std::fs::write(dir.join("bare.urdf"), bare).unwrap();
    let yaml = std::fs::read_to_string(&hand)
        .unwrap()
        .replace("urdf: three_fingered.urdf", "urdf: bare.urdf");
    std::fs::write(dir.join("bare.yaml"), yaml).unwrap();
    let bare_plan = dir.join("bare_cube.json");
    let child = Command::new(env!("CARGO_BIN_EXE_graspkit"))
        .args(["plan", "--hand"])
        .arg(dir.join("bare.yaml"))
        .args(["--object", "box:0.05,0.05,0.05", "--samples", "40"])
        .args(["--seed", "7", "--palm-thickness", "0", "--out"])
        .arg(&bare_plan)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let out = wait(child, RUN_TIMEOUT, "graspkit plan, no solids");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let child = Command::new(Path::new(ROOT).join(".venv/bin/python"))
        .arg(Path::new(ROOT).join("scripts/sim_check.py"))
        .arg("check")
        .arg(Path::new(ROOT).join("config/hands/three_fingered.urdf"))
        .arg(&bare_plan)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let out = wait(child, RUN_TIMEOUT, "scripts/sim_check.py check, no solids");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert_eq!(out.status.code(), Some(1), "{stdout}");
    assert!(stdout.contains(": palm "), "{stdout}");
    assert!(start.elapsed() < RUN_TIMEOUT);
    let _ = std::fs::remove_dir_all(&dir);
}
