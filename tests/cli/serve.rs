//! `omnibot serve`: the web page's folder on 127.0.0.1 — the files a browser asks for with the
//! types it needs, nothing outside the folder, and a clear error without a built page.

use crate::common::{omnibot, temp_dir};
use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpStream;
use std::process::{Command, Stdio};

/// One HTTP/1.0 GET: the status line's code, the Content-Type and the body.
fn get(port: u16, path: &str) -> (u16, String, Vec<u8>) {
    let mut s = TcpStream::connect(("127.0.0.1", port)).unwrap();
    write!(s, "GET {path} HTTP/1.0\r\nHost: 127.0.0.1\r\n\r\n").unwrap();
    let mut raw = Vec::new();
    s.read_to_end(&mut raw).unwrap();
    let split = raw.windows(4).position(|w| w == b"\r\n\r\n").unwrap();
    let head = String::from_utf8_lossy(&raw[..split]).into_owned();
    let code = head.split(' ').nth(1).unwrap().parse().unwrap();
    let ctype = head
        .lines()
        .find_map(|l| l.strip_prefix("Content-Type: "))
        .unwrap_or("")
        .to_string();
    (code, ctype, raw[split + 4..].to_vec())
}

#[test]
fn serve_gives_the_pages_files_with_their_types_and_nothing_outside() {
    let dir = temp_dir("serve");
    let page = dir.join("page");
    std::fs::create_dir_all(&page).unwrap();
    std::fs::write(page.join("index.html"), "<!doctype html>").unwrap();
    std::fs::write(page.join("omnibot_web_bg.wasm"), b"\0asm\x01\0\0\0").unwrap();
    std::fs::write(page.join("omnibot.js"), "export {}").unwrap();
    std::fs::write(page.join("omnibot_web.js"), "export {}").unwrap();
    std::fs::write(dir.join("secret.txt"), "outside").unwrap();
    let mut child = Command::new(env!("CARGO_BIN_EXE_omnibot"))
        .args(["serve", page.to_str().unwrap(), "--port", "0"])
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    let mut line = String::new();
    BufReader::new(child.stdout.take().unwrap())
        .read_line(&mut line)
        .unwrap();
    let port: u16 = line
        .trim()
        .rsplit_once("http://127.0.0.1:")
        .and_then(|(_, rest)| rest.split('/').next())
        .and_then(|p| p.parse().ok())
        .unwrap_or_else(|| panic!("serve printed {line:?}"));
    let (code, ctype, body) = get(port, "/");
    assert_eq!(
        (code, ctype.as_str(), &body[..]),
        (200, "text/html; charset=utf-8", &b"<!doctype html>"[..])
    );
    let (code, ctype, body) = get(port, "/omnibot_web_bg.wasm");
    assert_eq!(
        (code, ctype.as_str(), body.len()),
        (200, "application/wasm", 8)
    );
    assert_eq!(
        get(port, "/omnibot.js?v=2").1,
        "text/javascript; charset=utf-8"
    );
    assert_eq!(get(port, "/?scene=fleet.ron").0, 200);
    assert_eq!(get(port, "/../secret.txt").0, 404);
    assert_eq!(get(port, "/%2e%2e/secret.txt").0, 404);
    assert_eq!(get(port, "/nothing.js").0, 404);
    child.kill().unwrap();
    child.wait().unwrap();
}

#[test]
fn serve_without_a_built_page_says_how_to_build_it() {
    let dir = temp_dir("serve-empty");
    let o = omnibot(&["serve", dir.to_str().unwrap(), "--port", "0"]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(
        err.trim(),
        format!(
            "error: {}: no web page here (no index.html); build it first with `bash web/build.sh`",
            dir.display()
        )
    );
}

#[test]
fn serve_refuses_the_pages_source_folder_which_has_no_module() {
    let dir = temp_dir("serve-source");
    std::fs::write(dir.join("index.html"), "<!doctype html>").unwrap();
    let o = omnibot(&["serve", dir.to_str().unwrap(), "--port", "0"]);
    assert_eq!(o.status.code(), Some(2));
    assert_eq!(
        String::from_utf8_lossy(&o.stderr).trim(),
        format!(
            "error: {}: the web page is not built here (no omnibot_web.js); build it with \
             `bash web/build.sh` and serve its output (target/web-page)",
            dir.display()
        )
    );
}

#[test]
fn serve_on_a_port_in_use_says_so_and_how_to_pick_another() {
    let dir = temp_dir("serve-busy");
    for f in ["index.html", "omnibot_web.js", "omnibot_web_bg.wasm"] {
        std::fs::write(dir.join(f), "x").unwrap();
    }
    let taken = std::net::TcpListener::bind(("127.0.0.1", 0)).unwrap();
    let port = taken.local_addr().unwrap().port().to_string();
    let o = omnibot(&["serve", dir.to_str().unwrap(), "--port", &port]);
    assert_eq!(o.status.code(), Some(1));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.starts_with(&format!("error: cannot listen on 127.0.0.1:{port}: "))
            && err.trim_end().ends_with(
                "(another server there? pick a port with --port P, or --port 0 for any free one)"
            ),
        "{err}"
    );
}
