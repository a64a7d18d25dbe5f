//! `omnibot serve`: the web page's static files (`bash web/build.sh` writes them) on 127.0.0.1,
//! for a browser on this machine. Serves files inside the folder only, with the types a browser
//! needs (`application/wasm` for the module), and never caches: a rebuilt page shows at once.

use crate::{Failure, bad_input, failed};
use anyhow::anyhow;
use std::path::{Component, Path, PathBuf};

pub fn serve(dir: &Path, port: u16) -> Result<(), Failure> {
    if !dir.join("index.html").is_file() {
        return Err(bad_input(anyhow!(
            "{}: no web page here (no index.html); build it first with `bash web/build.sh`",
            dir.display()
        )));
    }
    // `web/` itself has an index.html: without the module the page would only say "loading".
    for built in ["omnibot_web.js", "omnibot_web_bg.wasm"] {
        if !dir.join(built).is_file() {
            return Err(bad_input(anyhow!(
                "{}: the web page is not built here (no {built}); build it with `bash web/build.sh` \
                 and serve its output (target/web-page)",
                dir.display()
            )));
        }
    }
    let server = tiny_http::Server::http(("127.0.0.1", port)).map_err(|e| {
        failed(anyhow!(
            "cannot listen on 127.0.0.1:{port}: {e} (another server there? pick a port with \
             --port P, or --port 0 for any free one)"
        ))
    })?;
    let addr = server
        .server_addr()
        .to_ip()
        .ok_or_else(|| failed(anyhow!("the server has no IP address")))?;
    outln!("serving {} at http://{addr}/ (Ctrl-C stops)", dir.display());
    for request in server.incoming_requests() {
        let response = respond(dir, request.method(), request.url());
        // A browser that went away mid-reply is no error of the server's.
        let _ = request.respond(response);
    }
    Ok(())
}

type Response = tiny_http::Response<std::io::Cursor<Vec<u8>>>;

fn respond(dir: &Path, method: &tiny_http::Method, url: &str) -> Response {
    if !matches!(method, tiny_http::Method::Get | tiny_http::Method::Head) {
        return text(405, "only GET and HEAD are served");
    }
    let Some(path) = file_of(dir, url) else {
        return text(404, "not found");
    };
    match std::fs::read(&path) {
        Ok(bytes) => {
            let mut r = tiny_http::Response::from_data(bytes)
                .with_header(header("Content-Type", content_type(&path)));
            r.add_header(header("Cache-Control", "no-cache"));
            r
        }
        Err(_) => text(404, "not found"),
    }
}

/// The file a URL names inside `dir` (`/` is index.html); `None` for anything that would leave it.
fn file_of(dir: &Path, url: &str) -> Option<PathBuf> {
    let path = url.split(['?', '#']).next().unwrap_or("");
    let rel = path.trim_start_matches('/');
    let rel = if rel.is_empty() { "index.html" } else { rel };
    let rel = Path::new(rel);
    if !rel.components().all(|c| matches!(c, Component::Normal(_))) {
        return None;
    }
    let full = dir.join(rel);
    full.is_file().then_some(full)
}

fn content_type(path: &Path) -> &'static str {
    match path.extension().and_then(|e| e.to_str()) {
        Some("html") => "text/html; charset=utf-8",
        Some("js") => "text/javascript; charset=utf-8",
        Some("css") => "text/css; charset=utf-8",
        Some("wasm") => "application/wasm",
        Some("json") => "application/json",
        Some("png") => "image/png",
        Some("ron" | "txt") => "text/plain; charset=utf-8",
        _ => "application/octet-stream",
    }
}

fn header(name: &str, value: &str) -> tiny_http::Header {
    // Both are ASCII constants of this file: the header is always valid.
    tiny_http::Header::from_bytes(name.as_bytes(), value.as_bytes())
        .unwrap_or_else(|_| unreachable!("constant header {name}"))
}

fn text(code: u16, body: &str) -> Response {
    tiny_http::Response::from_data(body.as_bytes().to_vec())
        .with_status_code(code)
        .with_header(header("Content-Type", "text/plain; charset=utf-8"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn urls_map_to_files_inside_the_folder_only() {
        let dir = std::env::temp_dir().join(format!("omnibot-serve-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join("index.html"), "<html>").unwrap();
        std::fs::write(dir.join("a.wasm"), b"\0asm").unwrap();
        assert_eq!(file_of(&dir, "/"), Some(dir.join("index.html")));
        assert_eq!(
            file_of(&dir, "/?scene=fleet.ron"),
            Some(dir.join("index.html"))
        );
        assert_eq!(file_of(&dir, "/a.wasm"), Some(dir.join("a.wasm")));
        assert_eq!(file_of(&dir, "/../etc/passwd"), None);
        assert_eq!(file_of(&dir, "//etc/passwd"), None);
        assert_eq!(file_of(&dir, "/missing.js"), None);
        assert_eq!(
            content_type(Path::new("x/omnibot_web_bg.wasm")),
            "application/wasm"
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
