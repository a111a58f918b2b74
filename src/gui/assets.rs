//! The page's files, embedded in the binary (built from `src/gui/web/` by
//! `scripts/build-gui.sh`; the built bundle is part of the sources, so `cargo
//! build` needs no npm). Requests map to this fixed table only.

/// (request path, content type, bytes).
pub const ASSETS: &[(&str, &str, &[u8])] = &[
    (
        "/",
        "text/html; charset=utf-8",
        include_bytes!("web/dist/index.html"),
    ),
    (
        "/index.html",
        "text/html; charset=utf-8",
        include_bytes!("web/dist/index.html"),
    ),
    (
        "/app.js",
        "text/javascript; charset=utf-8",
        include_bytes!("web/dist/app.js"),
    ),
    (
        "/app.css",
        "text/css; charset=utf-8",
        include_bytes!("web/dist/app.css"),
    ),
];

/// The asset of `path` (exact match), with its content type.
pub fn find(path: &str) -> Option<(&'static str, &'static [u8])> {
    ASSETS
        .iter()
        .find(|(p, _, _)| *p == path)
        .map(|(_, kind, bytes)| (*kind, *bytes))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_the_table_is_served() {
        assert!(find("/").is_some());
        assert!(find("/app.js").is_some());
        for p in [
            "/../Cargo.toml",
            "/app.js/..",
            "//etc/passwd",
            "/%2e%2e/Cargo.toml",
            "/src/gui/mod.rs",
        ] {
            assert!(find(p).is_none(), "{p}");
        }
    }
}
