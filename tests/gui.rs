//! `graspkit gui`: the server over raw HTTP (assets only, bounded bodies, loopback
//! by default, errors as JSON, `--scenario`), and the page in a real browser
//! (headless Chromium driven by Playwright: tests/gui/browser.mjs, installed by
//! scripts/setup-gui.sh).

use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpStream;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

const ROOT: &str = env!("CARGO_MANIFEST_DIR");
const BIN: &str = env!("CARGO_BIN_EXE_graspkit");

/// A running `graspkit gui`, killed when dropped.
struct Server {
    child: Child,
    url: String,
    port: u16,
}

impl Drop for Server {
    fn drop(&mut self) {
        // SIGTERM first (the server removes its upload folder), then SIGKILL.
        let _ = Command::new("kill")
            .arg(self.child.id().to_string())
            .status();
        let t0 = Instant::now();
        while t0.elapsed() < Duration::from_secs(5) {
            if let Ok(Some(_)) = self.child.try_wait() {
                return;
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn start(args: &[&str]) -> Server {
    let mut child = Command::new(BIN)
        .args(["gui", "--port", "0"])
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::inherit())
        .spawn()
        .expect("graspkit gui starts");
    let stdout = child.stdout.take().expect("stdout");
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let mut first = String::new();
        let mut r = BufReader::new(stdout);
        let _ = r.read_line(&mut first);
        let _ = tx.send(first);
        // Keep draining so the server never blocks on a full pipe.
        let _ = std::io::copy(&mut r, &mut std::io::sink());
    });
    let line = match rx.recv_timeout(Duration::from_secs(60)) {
        Ok(l) => l,
        Err(_) => {
            let _ = child.kill();
            panic!("graspkit gui printed no address within 60 s");
        }
    };
    let url = line
        .trim()
        .strip_prefix("graspkit gui: serving ")
        .unwrap_or_else(|| panic!("unexpected first line: {line:?}"))
        .to_string();
    let port = url
        .trim_end_matches('/')
        .rsplit(':')
        .next()
        .and_then(|p| p.parse().ok())
        .unwrap_or_else(|| panic!("no port in {url}"));
    Server { child, url, port }
}

/// One raw HTTP/1.1 request: (status, body).
fn request(port: u16, method: &str, path: &str, host: &str, body: &[u8]) -> (u16, Vec<u8>) {
    let mut s = TcpStream::connect(("127.0.0.1", port)).expect("connect");
    s.set_read_timeout(Some(Duration::from_secs(60))).unwrap();
    let head = format!(
        "{method} {path} HTTP/1.1\r\nHost: {host}\r\nConnection: close\r\nContent-Length: {}\r\nContent-Type: application/json\r\n\r\n",
        body.len()
    );
    s.write_all(head.as_bytes()).unwrap();
    // A refused body may close the connection before it is all sent.
    let _ = s.write_all(body);
    let mut raw = Vec::new();
    let _ = s.read_to_end(&mut raw);
    let text = String::from_utf8_lossy(&raw);
    let status: u16 = text
        .split_whitespace()
        .nth(1)
        .and_then(|c| c.parse().ok())
        .unwrap_or_else(|| panic!("no status line in {text:?}"));
    let at = raw
        .windows(4)
        .position(|w| w == b"\r\n\r\n")
        .map_or(raw.len(), |p| p + 4);
    (status, raw[at..].to_vec())
}

fn get(server: &Server, path: &str) -> (u16, Vec<u8>) {
    request(
        server.port,
        "GET",
        path,
        &format!("127.0.0.1:{}", server.port),
        b"",
    )
}

fn post(server: &Server, path: &str, body: &[u8]) -> (u16, Vec<u8>) {
    request(
        server.port,
        "POST",
        path,
        &format!("127.0.0.1:{}", server.port),
        body,
    )
}

fn json(body: &[u8]) -> serde_json::Value {
    serde_json::from_slice(body)
        .unwrap_or_else(|e| panic!("not JSON ({e}): {}", String::from_utf8_lossy(body)))
}

#[test]
fn binds_loopback_and_serves_only_its_assets() {
    let server = start(&[]);
    assert!(
        server.url.starts_with("http://127.0.0.1:"),
        "{}",
        server.url
    );
    let (status, page) = get(&server, "/");
    assert_eq!(status, 200);
    assert!(
        String::from_utf8_lossy(&page).contains("<canvas")
            || String::from_utf8_lossy(&page).contains("canvas-holder")
    );
    assert_eq!(get(&server, "/app.js").0, 200);
    for path in [
        "/../Cargo.toml",
        "/..%2fCargo.toml",
        "/src/gui/mod.rs",
        "//etc/passwd",
        "/app.js/../../Cargo.toml",
        "/Cargo.toml",
    ] {
        let (status, body) = get(&server, path);
        assert_eq!(status, 404, "{path}");
        assert!(json(&body)["error"].is_string(), "{path}");
    }
    // Another Host (DNS rebinding) is refused.
    let (status, _) = request(server.port, "GET", "/api/hands", "evil.example:80", b"");
    assert_eq!(status, 403);
    // Bad requests are JSON errors and the server goes on.
    let (status, body) = post(&server, "/api/update", b"{not json");
    assert_eq!(status, 400);
    assert!(json(&body)["error"]
        .as_str()
        .unwrap()
        .starts_with("state: "));
    let (status, body) = post(&server, "/api/upload/hand?name=h.yaml", b"fingers: [");
    assert_eq!(status, 400);
    assert!(
        json(&body)["error"]
            .as_str()
            .unwrap()
            .starts_with("h.yaml: "),
        "{}",
        String::from_utf8_lossy(&body)
    );
    let big = vec![b' '; 16 * 1024 * 1024 + 10];
    let (status, body) = post(&server, "/api/upload/object?name=m.stl", &big);
    assert_eq!(status, 413);
    assert!(json(&body)["error"].as_str().unwrap().contains("16 MiB"));
    let (status, body) = get(&server, "/api/hand?key=nope");
    assert_eq!(status, 400);
    assert!(json(&body)["error"]
        .as_str()
        .unwrap()
        .contains("unknown hand `nope`"));
    let (status, hands) = get(&server, "/api/hands");
    assert_eq!(status, 200);
    assert!(json(&hands)["builtin"]
        .as_array()
        .unwrap()
        .iter()
        .any(|h| h == "paradigmatic"));
}

/// Every number of two analyses equal to 1e-9 relative (the exported scenario
/// gives the object centre and normals explicitly, through the page's frames).
fn assert_same_numbers(a: &serde_json::Value, b: &serde_json::Value, at: &str) {
    use serde_json::Value;
    match (a, b) {
        (Value::Number(x), Value::Number(y)) => {
            let (x, y) = (x.as_f64().unwrap(), y.as_f64().unwrap());
            assert!(
                (x - y).abs() <= 1e-9 * x.abs().max(y.abs()).max(1.0),
                "{at}: {x} vs {y}"
            );
        }
        (Value::Array(x), Value::Array(y)) => {
            assert_eq!(x.len(), y.len(), "{at}: lengths");
            for (i, (x, y)) in x.iter().zip(y).enumerate() {
                assert_same_numbers(x, y, &format!("{at}[{i}]"));
            }
        }
        (Value::Object(x), Value::Object(y)) => {
            let keys = |m: &serde_json::Map<String, Value>| m.keys().cloned().collect::<Vec<_>>();
            assert_eq!(keys(x), keys(y), "{at}: keys");
            for (k, v) in x {
                if at.is_empty() && k == "name" {
                    continue;
                }
                assert_same_numbers(v, &y[k], &format!("{at}.{k}"));
            }
        }
        _ => assert_eq!(a, b, "{at}"),
    }
}

/// A scenario with what the page has no controls for: mixed contact types, a
/// stiffness block, an external wrench, `delta_zr`, a torsional coefficient, ε's
/// cone edges.
const MIXED: &str = r#"{
  "name": "mixed",
  "hand": "paradigmatic",
  "q": "santello_mean",
  "synergies": {"santello": 3},
  "contacts": [
    {"finger": 0, "link": 3, "alpha": 1.0, "type": "hard_finger"},
    {"finger": 1, "link": 3, "alpha": 0.8, "type": "soft_finger"},
    {"finger": 2, "link": 3, "alpha": 1.0, "type": "complete"},
    {"finger": 3, "link": 3, "alpha": 0.9, "type": "hard_finger"}
  ],
  "stiffness": {"contact": 2.5, "joint": 0.7, "synergy": 3.0},
  "delta_zr": [0.0, 0.5, -0.2],
  "force": {"mu": 0.6, "fmin": 0.5, "fmax": 25, "k": 0.02,
            "w": [0.0, 0.0, -1.5, 0.0, 0.0, 0.0], "torsional_coefficient": 1.5},
  "ferrari_canny": {"edges": 12}
}"#;

/// `graspkit analyze FILE`'s report.
fn analyze(p: &Path) -> serde_json::Value {
    let out = Command::new(BIN).arg("analyze").arg(p).output().unwrap();
    assert!(
        out.status.success(),
        "{}: {}",
        p.display(),
        String::from_utf8_lossy(&out.stderr)
    );
    json(&out.stdout)
}

/// A folder of this test binary's files.
fn test_dir(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(name);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// `graspkit gui --scenario FILE`: its starting state has `contacts` contacts, and
/// the scenario it exports analyses with every number of FILE's, as does the page's
/// update. Returns the server, the starting state, the exported scenario and its
/// report.
fn exports_the_same_analysis(
    scenario: &Path,
    contacts: usize,
    dir: &Path,
) -> (
    Server,
    serde_json::Value,
    serde_json::Value,
    serde_json::Value,
) {
    let what = scenario.display().to_string();
    let server = start(&["--scenario", scenario.to_str().unwrap()]);
    let (_, hands) = get(&server, "/api/hands");
    let start = json(&hands)["start"].clone();
    assert_eq!(start["grasp"].as_array().unwrap().len(), contacts, "{what}");
    let (status, text) = post(&server, "/api/scenario", start.to_string().as_bytes());
    assert_eq!(status, 200, "{what}: {}", String::from_utf8_lossy(&text));
    let name = scenario.file_stem().unwrap().to_string_lossy();
    let exported = dir.join(format!("{name}.exported.json"));
    std::fs::write(&exported, &text).unwrap();
    let (a, b) = (analyze(scenario), analyze(&exported));
    assert_same_numbers(&a, &b, "");
    assert!(
        a["quality"]["min_singular_value_G"].as_f64().unwrap() > 0.0,
        "{what}"
    );
    // The page's update answers with the same numbers as the exported file.
    let (status, update) = post(&server, "/api/update", start.to_string().as_bytes());
    assert_eq!(status, 200, "{what}");
    let update = json(&update);
    assert_eq!(update["analysis"]["quality"], b["quality"], "{what}");
    assert_eq!(
        update["analysis"]["ferrari_canny"], b["ferrari_canny"],
        "{what}"
    );
    assert_eq!(
        update["analysis"]["draw"]["contacts"]
            .as_array()
            .unwrap()
            .len(),
        contacts,
        "{what}"
    );
    (server, start, json(&text), b)
}

#[test]
fn the_state_of_a_scenario_exports_a_scenario_with_the_same_analysis() {
    let dir = test_dir("gui-scenario");
    let mixed = dir.join("mixed.json");
    std::fs::write(&mixed, MIXED).unwrap();
    let tripod = PathBuf::from(format!("{ROOT}/config/scenarios/tripod.json"));
    for (scenario, contacts) in [(&tripod, 3), (&mixed, 4)] {
        let what = scenario.display().to_string();
        let (server, start, _, b) = exports_the_same_analysis(scenario, contacts, &dir);
        let edges = if contacts == 4 { 12 } else { 8 };
        assert_eq!(b["ferrari_canny"]["edges"], edges, "{what}");
        // A new grasp keeps the blocks that do not depend on the contacts.
        let (status, grasped) = post(&server, "/api/grasp", start.to_string().as_bytes());
        assert_eq!(status, 200, "{what}: {}", String::from_utf8_lossy(&grasped));
        let kept = &json(&grasped)["kept"];
        assert!(kept.get("lambda").is_none(), "{what}: {kept}");
        assert_eq!(kept.get("w"), start["kept"].get("w"), "{what}");
        assert_eq!(
            kept.get("stiffness"),
            start["kept"].get("stiffness"),
            "{what}"
        );
    }
}

/// The tripod with a soft-finger palm contact between its fingertip contacts.
const PALM: &str = r#"{
  "name": "palm",
  "hand": "paradigmatic",
  "q": "santello_mean",
  "synergies": {"santello": 4},
  "contacts": [
    {"finger": 0, "link": 3, "alpha": 1.0, "type": "hard_finger"},
    {"palm": [-16.0, 45.0, 0.0], "type": "soft_finger"},
    {"finger": 1, "link": 3, "alpha": 1.0, "type": "hard_finger"},
    {"finger": 2, "link": 3, "alpha": 1.0, "type": "hard_finger"}
  ],
  "stiffness": {"contact": 2.0, "joint": 0.5},
  "force": {"mu": 0.5, "fmin": 1, "fmax": 30, "w": [0.0, 0.0, -1.0, 0.0, 0.0, 0.0]}
}"#;

#[test]
fn a_scenario_with_a_palm_contact_keeps_it_in_the_grasp_and_the_export() {
    let dir = test_dir("gui-palm");
    let file = dir.join("palm.json");
    std::fs::write(&file, PALM).unwrap();
    let (server, start, exported, report) = exports_the_same_analysis(&file, 4, &dir);
    let palm = serde_json::json!([-16.0, 45.0, 0.0]);
    assert_eq!(start["grasp"][1]["palm"], palm, "{start}");
    assert_eq!(
        exported["contacts"][1],
        serde_json::json!({"palm": palm, "type": "soft_finger"})
    );
    assert_eq!(report["contact_points"][1], palm);
    // A new grasp is the detected link contacts followed by the palm contact.
    let (_, closed) = post(&server, "/api/close", start.to_string().as_bytes());
    let mut state = start.clone();
    state["q0"] = json(&closed)["q0"].clone();
    let (status, grasped) = post(&server, "/api/grasp", state.to_string().as_bytes());
    assert_eq!(status, 200, "{}", String::from_utf8_lossy(&grasped));
    let grasp = json(&grasped)["grasp"].as_array().unwrap().clone();
    assert!(grasp.len() > 1, "{grasp:?}");
    let last = grasp.last().unwrap();
    assert_eq!(last["palm"], palm);
    assert_eq!(last["type"], "soft_finger");
    assert_eq!(last["normal"], start["grasp"][1]["normal"]);
    assert_eq!(grasp.iter().filter(|c| c.get("palm").is_some()).count(), 1);
    state["grasp"] = serde_json::Value::Array(grasp.clone());
    let (status, text) = post(&server, "/api/scenario", state.to_string().as_bytes());
    assert_eq!(status, 200, "{}", String::from_utf8_lossy(&text));
    assert_eq!(json(&text)["contacts"][grasp.len() - 1]["palm"], palm);
    // Released, the grasp has no palm contact: the next one is links only.
    state["grasp"] = serde_json::json!([]);
    let (status, grasped) = post(&server, "/api/grasp", state.to_string().as_bytes());
    assert_eq!(status, 200, "{}", String::from_utf8_lossy(&grasped));
    assert!(json(&grasped)["grasp"]
        .as_array()
        .unwrap()
        .iter()
        .all(|c| c.get("palm").is_none()));
    // A palm contact with a link is refused, naming the form.
    let mut bad = start.clone();
    bad["grasp"][1]["finger"] = serde_json::json!(0);
    let (status, body) = post(&server, "/api/update", bad.to_string().as_bytes());
    assert_eq!(status, 400);
    let error = json(&body)["error"].as_str().unwrap().to_string();
    assert!(error.contains("a palm contact (`palm`)"), "{error}");
}

/// The three-fingered hand (8 joints) with two synergies of its own: all joints
/// flexing, and the two thumb-side fingers spreading.
const MATRIX_S: [[f64; 2]; 8] = [
    [0.5, 0.0],
    [0.5, 0.0],
    [0.0, 0.6],
    [0.5, 0.0],
    [0.5, 0.1],
    [0.0, -0.6],
    [0.5, 0.0],
    [0.5, -0.1],
];

fn three_fingered_scenario(synergies: serde_json::Value) -> String {
    serde_json::json!({
        "name": "three_fingered_synergies",
        "hand": "three_fingered",
        "q": [0.813, 0.6131, 0.7428, 0.4892, 0.7531, 0.7964, 0.1611, 0.1791],
        "synergies": synergies,
        "contacts": [
            {"finger": 2, "link": 2, "alpha": 1.0, "type": "hard_finger"},
            {"finger": 0, "link": 1, "alpha": 1.0, "type": "soft_finger"},
            {"finger": 1, "link": 2, "alpha": 1.0, "type": "hard_finger"}
        ],
        "stiffness": {"contact": 1.5, "synergy": 2.0},
        "delta_zr": [0.2, -0.1],
        "force": {"mu": 0.37, "fmin": 1, "fmax": 30,
                  "w": [0.121, -0.503, -0.446, 0.545, 0.015, 0.123]}
    })
    .to_string()
}

#[test]
fn a_scenario_with_its_own_synergy_matrix_gets_its_sliders_and_exports_it() {
    let dir = test_dir("gui-synergy-matrix");
    let matrix = serde_json::json!(MATRIX_S);
    let file = dir.join("matrix.json");
    std::fs::write(
        &file,
        three_fingered_scenario(serde_json::json!({ "matrix": matrix })),
    )
    .unwrap();
    // The same synergies from a synergy file.
    std::fs::write(
        dir.join("three_fingered_synergies.json"),
        serde_json::json!({"hand": "three_fingered", "q0": vec![0.0; 8], "S": matrix}).to_string(),
    )
    .unwrap();
    let from_file = dir.join("from_file.json");
    std::fs::write(
        &from_file,
        three_fingered_scenario(serde_json::json!({"file": "three_fingered_synergies.json"})),
    )
    .unwrap();
    for scenario in [&file, &from_file] {
        let what = scenario.display().to_string();
        let (server, start, exported, _) = exports_the_same_analysis(scenario, 3, &dir);
        assert_eq!(start["synergies"], 2, "{what}");
        assert_eq!(start["synergy_matrix"], matrix, "{what}");
        assert_eq!(start["z"], serde_json::json!([0.0, 0.0]), "{what}");
        assert_eq!(
            exported["synergies"],
            serde_json::json!({ "matrix": matrix })
        );
        // The sliders move the joints along the columns: q = q0 + S z.
        let mut state = start.clone();
        state["z"] = serde_json::json!([0.3, -0.2]);
        let (status, update) = post(&server, "/api/update", state.to_string().as_bytes());
        assert_eq!(status, 200, "{what}");
        let q = json(&update)["q"].clone();
        for (j, row) in MATRIX_S.iter().enumerate() {
            let want = start["q0"][j].as_f64().unwrap() + 0.3 * row[0] - 0.2 * row[1];
            let got = q[j].as_f64().unwrap();
            assert!((got - want).abs() < 1e-12, "{what}: q[{j}] {got} vs {want}");
        }
        // One synergy: the first column alone is exported.
        let mut one = start.clone();
        one["synergies"] = serde_json::json!(1);
        one["z"] = serde_json::json!([0.0]);
        one["kept"] = serde_json::json!({});
        let (status, text) = post(&server, "/api/scenario", one.to_string().as_bytes());
        assert_eq!(status, 200, "{what}: {}", String::from_utf8_lossy(&text));
        let column: Vec<[f64; 1]> = MATRIX_S.iter().map(|r| [r[0]]).collect();
        assert_eq!(
            json(&text)["synergies"],
            serde_json::json!({ "matrix": column })
        );
        // Bad matrices and counts are errors naming the field.
        for (field, value, message) in [
            (
                "synergy_matrix",
                serde_json::json!([[1.0, 0.0]]),
                "synergy_matrix",
            ),
            (
                "synergy_matrix",
                serde_json::json!([[1.0], [0.0, 1.0], [0.0], [0.0], [0.0], [0.0], [0.0], [0.0]]),
                "synergy_matrix[1]",
            ),
            ("synergies", serde_json::json!(3), "synergies"),
        ] {
            let mut bad = start.clone();
            bad[field] = value;
            let (status, body) = post(&server, "/api/update", bad.to_string().as_bytes());
            assert_eq!(status, 400, "{what}: {field}");
            let error = json(&body)["error"].as_str().unwrap().to_string();
            assert!(error.starts_with(&format!("{message}: ")), "{error}");
        }
    }
}

#[test]
fn a_scenario_that_does_not_analyse_is_an_error_naming_the_field() {
    let dir = test_dir("gui-bad-scenario");
    let file = dir.join("bad.json");
    std::fs::write(
        &file,
        three_fingered_scenario(serde_json::json!({"matrix": [[1.0, 0.0], [0.0, 1.0]]})),
    )
    .unwrap();
    let out = Command::new(BIN)
        .args(["gui", "--port", "0", "--scenario"])
        .arg(&file)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("synergies.matrix"), "{err}");
}

#[test]
fn an_uploaded_hand_is_kept_in_a_private_folder_removed_on_exit() {
    let server = start(&[]);
    let hand = std::fs::read(format!("{ROOT}/config/hands/three_fingered.yaml")).unwrap();
    let (status, info) = post(
        &server,
        "/api/upload/hand?name=..%2F..%2Fmy%20hand.yaml",
        &hand,
    );
    assert_eq!(status, 200, "{}", String::from_utf8_lossy(&info));
    let info = json(&info);
    assert_eq!(info["name"], "three_fingered");
    let key = info["key"].as_str().unwrap().to_string();
    // The state it starts with analyses once grasped; its scenario names the file by
    // its (cleaned) name.
    let mut state = info["state"].clone();
    let (_, closed) = post(&server, "/api/close", state.to_string().as_bytes());
    state["q0"] = json(&closed)["q0"].clone();
    let (status, grasp) = post(&server, "/api/grasp", state.to_string().as_bytes());
    assert_eq!(status, 200, "{}", String::from_utf8_lossy(&grasp));
    state["grasp"] = json(&grasp)["grasp"].clone();
    let (status, text) = post(&server, "/api/scenario", state.to_string().as_bytes());
    assert_eq!(status, 200, "{}", String::from_utf8_lossy(&text));
    assert_eq!(json(&text)["hand"], "my_hand.yaml");
    assert_eq!(state["hand"], key.as_str());
    let dir = std::env::temp_dir().join(format!(
        "graspkit-gui-{}-{}",
        server.child.id(),
        server.port
    ));
    assert!(dir.is_dir(), "{}", dir.display());
    let files: Vec<_> = walk(&dir);
    assert_eq!(files.len(), 1, "{files:?}");
    assert!(files[0].ends_with("my_hand.yaml"));
    drop(server);
    assert!(
        !dir.exists(),
        "{} is left after the server ended",
        dir.display()
    );
}

fn walk(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            out.extend(walk(&p));
        } else {
            out.push(p);
        }
    }
    out
}

#[test]
fn a_missing_scenario_is_an_error() {
    let out = Command::new(BIN)
        .args(["gui", "--port", "0", "--scenario", "/nonexistent/s.json"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("cannot read /nonexistent/s.json"), "{err}");
}

/// Runs a command to completion within `limit`, killing it past that.
fn run_bounded(cmd: &mut Command, limit: Duration, what: &str) -> std::process::Output {
    let mut child = cmd
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap_or_else(|e| panic!("{what}: cannot start: {e}"));
    let (mut out, mut err) = (child.stdout.take().unwrap(), child.stderr.take().unwrap());
    let o = std::thread::spawn(move || {
        let mut v = Vec::new();
        let _ = out.read_to_end(&mut v);
        v
    });
    let e = std::thread::spawn(move || {
        let mut v = Vec::new();
        let _ = err.read_to_end(&mut v);
        v
    });
    let t0 = Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        if t0.elapsed() > limit {
            let _ = child.kill();
            let _ = child.wait();
            panic!(
                "{what}: no answer within {} s\n{}",
                limit.as_secs(),
                String::from_utf8_lossy(&e.join().unwrap_or_default())
            );
        }
        std::thread::sleep(Duration::from_millis(50));
    };
    std::process::Output {
        status,
        stdout: o.join().unwrap_or_default(),
        stderr: e.join().unwrap_or_default(),
    }
}

#[test]
fn the_page_works_in_headless_chromium() {
    let setup = run_bounded(
        Command::new("bash").arg(format!("{ROOT}/scripts/setup-gui.sh")),
        Duration::from_secs(900),
        "scripts/setup-gui.sh",
    );
    assert!(
        setup.status.success(),
        "scripts/setup-gui.sh failed (Chromium and playwright-core are needed for this test):\n{}",
        String::from_utf8_lossy(&setup.stderr)
    );
    let server = start(&[]);
    let out_dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("gui-browser");
    let _ = std::fs::remove_dir_all(&out_dir);
    let scenario = test_dir("gui-browser-scenario").join("synergies.json");
    std::fs::write(
        &scenario,
        three_fingered_scenario(serde_json::json!({ "matrix": MATRIX_S })),
    )
    .unwrap();
    let with_scenario = start(&["--scenario", scenario.to_str().unwrap()]);
    let run = run_bounded(
        Command::new("node")
            .arg(format!("{ROOT}/tests/gui/browser.mjs"))
            .arg(&server.url)
            .arg(BIN)
            .arg(&out_dir)
            .arg("--recording")
            .arg(format!("{ROOT}/bags/paradigmatic_santello1_tripod.mcap"))
            .arg("--config")
            .arg(format!("{ROOT}/bags/paradigmatic_santello.yaml"))
            .arg("--scenario-url")
            .arg(&with_scenario.url)
            .current_dir(format!("{ROOT}/tests/gui")),
        Duration::from_secs(240),
        "tests/gui/browser.mjs",
    );
    let stdout = String::from_utf8_lossy(&run.stdout);
    eprintln!("{stdout}");
    assert!(
        run.status.success(),
        "the browser test failed:\n{}\n{}",
        stdout,
        String::from_utf8_lossy(&run.stderr)
    );
    assert!(out_dir.join("gui.png").is_file());
}

#[test]
fn the_embedded_page_is_what_its_sources_build() {
    let check = run_bounded(
        Command::new("bash")
            .arg(format!("{ROOT}/scripts/build-gui.sh"))
            .arg("--check"),
        Duration::from_secs(300),
        "scripts/build-gui.sh --check",
    );
    assert!(
        check.status.success(),
        "scripts/build-gui.sh --check failed:\n{}",
        String::from_utf8_lossy(&check.stderr)
    );
}
