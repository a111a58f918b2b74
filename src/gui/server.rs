//! The HTTP side of the GUI: tiny_http on a loopback address by default, a few
//! threads answering requests, the embedded assets and the JSON API.
//!
//! Requests map to a fixed table: the embedded assets by exact path and the API
//! routes; nothing else is served (no file of the server's disk is readable
//! through it). Bodies are bounded ([`MAX_UPLOAD_BYTES`]); every error is a JSON
//! `{"error": …}` answer, and a panic in a handler is caught and answered the
//! same way, so the server keeps serving.

use super::api;
use super::assets;
use super::session::{Registry, State};
use crate::formats::InputError;
use serde_json::{json, Value};
use std::io::Read;
use std::net::{IpAddr, SocketAddr};
use std::sync::Arc;

/// The largest upload (a hand, a mesh, a recording): 16 MiB.
pub const MAX_UPLOAD_BYTES: usize = 16 * 1024 * 1024;

/// The largest JSON request (a state): 1 MiB.
pub const MAX_JSON_BYTES: usize = 1024 * 1024;

/// Threads answering requests.
const WORKERS: usize = 4;

/// Where and how to serve.
#[derive(Debug, Clone)]
pub struct GuiOptions {
    /// Address to bind (loopback by default).
    pub address: IpAddr,
    /// Port (0: any free port).
    pub port: u16,
    /// A scenario to start with (its hand, joints, synergies and grasp).
    pub scenario: Option<crate::formats::scenario::Scenario>,
}

/// A bound GUI server.
pub struct Gui {
    server: Arc<tiny_http::Server>,
    ctx: Arc<Context>,
    addr: SocketAddr,
}

/// What every request handler reads.
struct Context {
    registry: Registry,
    /// The starting state of `--scenario`, if given.
    start: Option<Value>,
    /// Host headers accepted (loopback binding: the loopback names of the port,
    /// against DNS rebinding); `None`: any.
    hosts: Option<Vec<String>>,
    upload_dir: std::path::PathBuf,
}

impl Drop for Context {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.upload_dir);
    }
}

/// An error answer: status and message.
struct Failure(u16, String);

impl From<InputError> for Failure {
    fn from(e: InputError) -> Self {
        Failure(400, e.to_string())
    }
}

type Answer = Result<(u16, &'static str, Vec<u8>), Failure>;

fn json_answer(v: &Value) -> Answer {
    Ok((200, "application/json", v.to_string().into_bytes()))
}

impl Gui {
    /// Binds the server.
    ///
    /// # Errors
    /// The address cannot be bound; the `--scenario` cannot be loaded.
    pub fn bind(options: GuiOptions) -> Result<Gui, InputError> {
        let addr = SocketAddr::new(options.address, options.port);
        let cannot_listen = |e: &dyn std::fmt::Display| InputError::Invalid {
            field: "--port".into(),
            message: format!("cannot listen on {addr}: {e}"),
        };
        let listener = listener(addr).map_err(|e| cannot_listen(&e))?;
        let server =
            tiny_http::Server::from_listener(listener, None).map_err(|e| cannot_listen(&e))?;
        let addr = server
            .server_addr()
            .to_ip()
            .ok_or_else(|| InputError::Invalid {
                field: "--address".into(),
                message: "not an IP address".into(),
            })?;
        let upload_dir = std::env::temp_dir().join(format!(
            "graspkit-gui-{}-{}",
            std::process::id(),
            addr.port()
        ));
        let registry = Registry::new(upload_dir.clone());
        let start = match &options.scenario {
            Some(s) => Some(super::start::state_of_scenario(&registry, s)?),
            None => None,
        };
        let hosts = addr.ip().is_loopback().then(|| {
            let p = addr.port();
            vec![
                format!("127.0.0.1:{p}"),
                format!("localhost:{p}"),
                format!("[::1]:{p}"),
                format!("{}:{p}", addr.ip()),
            ]
        });
        Ok(Gui {
            server: Arc::new(server),
            ctx: Arc::new(Context {
                registry,
                start,
                hosts,
                upload_dir,
            }),
            addr,
        })
    }

    /// The bound address.
    pub fn addr(&self) -> SocketAddr {
        self.addr
    }

    /// The private folder of the uploaded hand files (removed when the server
    /// is dropped; a process ended by a signal should remove it itself).
    pub fn upload_dir(&self) -> &std::path::Path {
        &self.ctx.upload_dir
    }

    /// The page's address.
    pub fn url(&self) -> String {
        match self.addr {
            SocketAddr::V6(a) => format!("http://[{}]:{}/", a.ip(), a.port()),
            SocketAddr::V4(a) => format!("http://{}:{}/", a.ip(), a.port()),
        }
    }

    /// Serves until the process ends.
    pub fn serve(self) {
        let mut threads = Vec::new();
        for _ in 0..WORKERS {
            let server = Arc::clone(&self.server);
            let ctx = Arc::clone(&self.ctx);
            threads.push(std::thread::spawn(move || {
                while let Ok(rq) = server.recv() {
                    answer(&ctx, rq);
                }
            }));
        }
        for t in threads {
            let _ = t.join();
        }
    }
}

/// A listening socket with `TCP_NODELAY`, which the accepted connections inherit
/// (Linux): tiny_http writes an answer's head and body separately, and with Nagle's
/// algorithm a body shorter than a segment would wait for the browser's delayed
/// acknowledgement of the head (40 ms) before leaving.
fn listener(addr: SocketAddr) -> std::io::Result<std::net::TcpListener> {
    use socket2::{Domain, Protocol, Socket, Type};
    let socket = Socket::new(Domain::for_address(addr), Type::STREAM, Some(Protocol::TCP))?;
    #[cfg(unix)]
    socket.set_reuse_address(true)?;
    socket.set_tcp_nodelay(true)?;
    socket.bind(&addr.into())?;
    socket.listen(128)?;
    Ok(socket.into())
}

fn header<'a>(rq: &'a tiny_http::Request, name: &str) -> Option<&'a str> {
    rq.headers()
        .iter()
        .find(|h| h.field.as_str().as_str().eq_ignore_ascii_case(name))
        .map(|h| h.value.as_str())
}

fn answer(ctx: &Context, mut rq: tiny_http::Request) {
    let result = if ctx
        .hosts
        .as_ref()
        .is_some_and(|hosts| !header(&rq, "Host").is_some_and(|h| hosts.iter().any(|k| k == h)))
    {
        Err(Failure(
            403,
            "this server answers its loopback address only".into(),
        ))
    } else {
        std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| route(ctx, &mut rq)))
            .unwrap_or_else(|_| {
                Err(Failure(
                    500,
                    "internal error (the request was dropped; the server goes on)".into(),
                ))
            })
    };
    let (status, kind, body) = match result {
        Ok(a) => a,
        Err(Failure(status, message)) => (
            status,
            "application/json",
            json!({"error": message}).to_string().into_bytes(),
        ),
    };
    let mut response = tiny_http::Response::from_data(body).with_status_code(status);
    for (k, v) in [
        ("Content-Type", kind),
        ("X-Content-Type-Options", "nosniff"),
        ("Cache-Control", "no-store"),
        (
            "Content-Security-Policy",
            "default-src 'self'; img-src 'self' data: blob:; style-src 'self' 'unsafe-inline'",
        ),
    ] {
        if let Ok(h) = tiny_http::Header::from_bytes(k.as_bytes(), v.as_bytes()) {
            response.add_header(h);
        }
    }
    let _ = rq.respond(response);
}

/// Percent-decoding of a query value (`+` is a space).
fn decode(s: &str) -> String {
    let b = s.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        match b[i] {
            b'+' => out.push(b' '),
            b'%' if i + 2 < b.len() => {
                match u8::from_str_radix(std::str::from_utf8(&b[i + 1..i + 3]).unwrap_or("zz"), 16)
                {
                    Ok(v) => {
                        out.push(v);
                        i += 2;
                    }
                    Err(_) => out.push(b'%'),
                }
            }
            c => out.push(c),
        }
        i += 1;
    }
    String::from_utf8_lossy(&out).into_owned()
}

fn query(q: &str, key: &str) -> Option<String> {
    q.split('&').find_map(|kv| {
        let (k, v) = kv.split_once('=').unwrap_or((kv, ""));
        (k == key).then(|| decode(v))
    })
}

fn body(rq: &mut tiny_http::Request, limit: usize, what: &str) -> Result<Vec<u8>, Failure> {
    let too_large = || {
        Failure(
            413,
            format!(
                "{what}: larger than the limit of {} MiB",
                limit / (1024 * 1024)
            ),
        )
    };
    if rq.body_length().is_some_and(|n| n > limit) {
        return Err(too_large());
    }
    let mut bytes = Vec::new();
    rq.as_reader()
        .take(limit as u64 + 1)
        .read_to_end(&mut bytes)
        .map_err(|e| Failure(400, format!("{what}: cannot read the request: {e}")))?;
    if bytes.len() > limit {
        return Err(too_large());
    }
    Ok(bytes)
}

fn state(rq: &mut tiny_http::Request) -> Result<State, Failure> {
    let bytes = body(rq, MAX_JSON_BYTES, "state")?;
    serde_json::from_slice(&bytes).map_err(|e| Failure(400, format!("state: {e}")))
}

fn route(ctx: &Context, rq: &mut tiny_http::Request) -> Answer {
    let url = rq.url().to_string();
    let (path, q) = url.split_once('?').unwrap_or((url.as_str(), ""));
    let get = matches!(
        rq.method(),
        tiny_http::Method::Get | tiny_http::Method::Head
    );
    let post = *rq.method() == tiny_http::Method::Post;
    if get {
        if let Some((kind, bytes)) = assets::find(path) {
            return Ok((200, kind, bytes.to_vec()));
        }
    }
    let reg = &ctx.registry;
    let file_name = || query(q, "name").unwrap_or_default();
    match (path, get, post) {
        ("/api/hands", true, _) => {
            let mut v = api::hands();
            v["start"] = ctx.start.clone().unwrap_or(Value::Null);
            json_answer(&v)
        }
        ("/api/hand", true, _) => {
            let key = query(q, "key").unwrap_or_default();
            json_answer(&api::hand_info(reg, &key)?)
        }
        ("/api/update", _, true) => json_answer(&api::update(reg, &state(rq)?)?),
        ("/api/close", _, true) => json_answer(&api::close(reg, &state(rq)?)?),
        ("/api/grasp", _, true) => json_answer(&api::grasp(reg, &state(rq)?)?),
        ("/api/scenario", _, true) => Ok((
            200,
            "application/json",
            api::scenario_text(reg, &state(rq)?)?.into_bytes(),
        )),
        ("/api/figure", _, true) => {
            let png = query(q, "format").as_deref() == Some("png");
            let bytes = api::figure(reg, &state(rq)?, png)?;
            Ok((200, if png { "image/png" } else { "image/svg+xml" }, bytes))
        }
        ("/api/upload/hand", _, true) => {
            let name = file_name();
            let bytes = body(rq, MAX_UPLOAD_BYTES, &name)?;
            let (id, _) = reg.upload_hand(&name, &bytes)?;
            json_answer(&api::hand_info(reg, &id)?)
        }
        ("/api/upload/object", _, true) => {
            let name = file_name();
            let bytes = body(rq, MAX_UPLOAD_BYTES, &name)?;
            let (id, mesh) = reg.upload_mesh(&name, &bytes)?;
            json_answer(&json!({"id": id, "mesh": mesh}))
        }
        ("/api/upload/config", _, true) => {
            let name = file_name();
            let bytes = body(rq, MAX_UPLOAD_BYTES, &name)?;
            let cfg = super::recording::parse_config(&name, &bytes)?;
            json_answer(&json!({"id": reg.add_config(cfg), "name": name}))
        }
        ("/api/upload/recording", _, true) => {
            let name = file_name();
            let config = match query(q, "config").filter(|c| !c.is_empty()) {
                Some(id) => Some(reg.config(&id)?),
                None => None,
            };
            let bytes = body(rq, MAX_UPLOAD_BYTES, &name)?;
            json_answer(&super::recording::open(reg, &name, &bytes, config)?)
        }
        ("/api/recording/frame", true, _) => {
            let id = query(q, "id").unwrap_or_default();
            let index: usize = query(q, "index")
                .and_then(|i| i.parse().ok())
                .ok_or_else(|| Failure(400, "index: not a number".into()))?;
            json_answer(&super::recording::frame(reg, &id, index)?)
        }
        _ if path.starts_with("/api/") => Err(Failure(
            405,
            format!("{} {path}: no such request", rq.method()),
        )),
        _ => Err(Failure(404, format!("{path}: not found"))),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn query_values_are_percent_decoded() {
        assert_eq!(
            query("a=1&name=my%20hand.yaml", "name").as_deref(),
            Some("my hand.yaml")
        );
        assert_eq!(query("name=a+b%2", "name").as_deref(), Some("a b%2"));
        assert_eq!(query("x=1", "name"), None);
        assert_eq!(decode("%zz%41"), "%zzA");
    }
}
