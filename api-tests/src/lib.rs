//! Helpers for black-box tests of the GraspLab HTTP API: start the real binary on a free port.

use serde_json::Value;
use std::io::{BufRead, BufReader, Read, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdout, Command, Stdio};
use std::time::Duration;

pub mod browser;

/// The `grasplab` binary under test: `$GRASPLAB_BIN`, or the one cargo built beside this test.
pub fn binary() -> PathBuf {
    if let Some(p) = std::env::var_os("GRASPLAB_BIN") {
        return p.into();
    }
    // Test executables live in target/<profile>/deps; the binary in target/<profile>.
    let exe = std::env::current_exe().expect("test executable path");
    let dir = exe
        .parent()
        .and_then(Path::parent)
        .expect("target/<profile>");
    let bin = dir.join(format!("grasplab{}", std::env::consts::EXE_SUFFIX));
    assert!(
        bin.exists(),
        "{} is missing: run `cargo test --workspace`",
        bin.display()
    );
    bin
}

/// A running server process on a free loopback port, killed when dropped.
pub struct Server {
    child: Child,
    /// The data directory when the server owns a temporary one.
    _data: Option<tempfile::TempDir>,
    /// Base URL, e.g. `http://127.0.0.1:40123`.
    pub url: String,
    /// The access token the server printed at start (it generates one when bound beyond
    /// loopback without `--token-file`).
    pub printed_token: Option<String>,
    agent: ureq::Agent,
}

impl Server {
    /// Starts `grasplab serve` on port 0 with `data_dir` and waits for its listening line.
    pub fn start(data_dir: &Path) -> Self {
        Self::start_at(data_dir, "127.0.0.1:0")
    }

    /// Starts `grasplab serve` on `addr` (e.g. the address of a server just killed, to restart
    /// it where its clients reconnect) with `data_dir`, and waits for its listening line.
    pub fn start_at(data_dir: &Path, addr: &str) -> Self {
        Self::start_with(data_dir, addr, &[])
    }

    /// Like [`start_at`](Self::start_at), with more `serve` options. A server bound to the
    /// unspecified address (`0.0.0.0:0`) is reached over loopback.
    pub fn start_with(data_dir: &Path, addr: &str, options: &[&str]) -> Self {
        let mut command = Command::new(binary());
        command
            .args(["serve", "--addr", addr])
            .args(options)
            .arg("--data-dir")
            .arg(data_dir);
        let (child, mut stdout, url) = spawn_listening(command, "grasplab listening on ");
        let url = url.replace("://0.0.0.0:", "://127.0.0.1:");
        // A generated token is printed on the next line, at once; an open server prints nothing
        // more, so the line is only read when the server needs a token it generated.
        let needs_generated = !addr.starts_with("127.") && !options.contains(&"--token-file");
        let printed_token = needs_generated.then(|| {
            let mut line = String::new();
            stdout.read_line(&mut line).expect("read the token line");
            line.trim()
                .strip_prefix("grasplab access token: ")
                .unwrap_or_else(|| panic!("unexpected second line {line:?}"))
                .to_owned()
        });
        // Keep draining stdout so the server never blocks on a full pipe.
        std::thread::spawn(move || std::io::copy(&mut stdout, &mut std::io::sink()));
        let agent: ureq::Agent = ureq::Agent::config_builder()
            .http_status_as_error(false)
            .timeout_global(Some(Duration::from_secs(60)))
            .build()
            .into();
        Self {
            child,
            _data: None,
            url,
            printed_token,
            agent,
        }
    }

    /// Starts a server with a fresh temporary data directory that lives as long as it does.
    pub fn start_temp() -> Self {
        let data = tempfile::tempdir().expect("temporary data directory");
        let mut server = Self::start(data.path());
        server._data = Some(data);
        server
    }

    /// The `host:port` the server listens on.
    pub fn addr(&self) -> &str {
        self.url.strip_prefix("http://").unwrap_or(&self.url)
    }

    /// GET returning the status and the raw body.
    pub fn get_bytes(&self, path: &str) -> (u16, Vec<u8>) {
        let mut res = self
            .agent
            .get(format!("{}{path}", self.url))
            .call()
            .unwrap_or_else(|e| panic!("GET {path}: {e}"));
        let status = res.status().as_u16();
        let body = res
            .body_mut()
            .with_config()
            .limit(64 * 1024 * 1024)
            .read_to_vec()
            .unwrap_or_default();
        (status, body)
    }

    /// POST of a raw body with a content type, returning the status and the JSON answer.
    pub fn post_bytes(&self, path: &str, content_type: &str, body: &[u8]) -> (u16, Value) {
        let mut res = self
            .agent
            .post(format!("{}{path}", self.url))
            .header("content-type", content_type)
            .send(body)
            .unwrap_or_else(|e| panic!("POST {path}: {e}"));
        let status = res.status().as_u16();
        let bytes = res
            .body_mut()
            .with_config()
            .limit(64 * 1024 * 1024)
            .read_to_vec()
            .unwrap_or_default();
        (
            status,
            serde_json::from_slice(&bytes).unwrap_or(Value::Null),
        )
    }

    /// POST of one file as the `file` part of a multipart form.
    pub fn upload(&self, path: &str, file_name: &str, content: &[u8]) -> (u16, Value) {
        let mut body = format!(
            "--XBOUNDARY\r\nContent-Disposition: form-data; name=\"file\"; filename=\"{file_name}\"\r\n\
             Content-Type: application/octet-stream\r\n\r\n"
        )
        .into_bytes();
        body.extend_from_slice(content);
        body.extend_from_slice(b"\r\n--XBOUNDARY--\r\n");
        self.post_bytes(path, "multipart/form-data; boundary=XBOUNDARY", &body)
    }

    /// Kills the process with SIGKILL (no clean shutdown) and waits for it to end.
    pub fn kill(mut self) {
        self.child.kill().expect("kill server");
        self.child.wait().expect("reap server");
    }

    /// Sends a request with an optional raw body; returns the status and the JSON answer
    /// (`Null` for an empty answer).
    pub fn raw(&self, method: &str, path: &str, body: Option<&[u8]>) -> (u16, Value) {
        self.raw_as(None, method, path, body)
    }

    /// [`raw`](Self::raw) with `Authorization: Bearer TOKEN` when `token` is given.
    pub fn raw_as(
        &self,
        token: Option<&str>,
        method: &str,
        path: &str,
        body: Option<&[u8]>,
    ) -> (u16, Value) {
        let url = format!("{}{}", self.url, path);
        let bearer = token.map(|t| format!("Bearer {t}"));
        let res = match (method, body) {
            ("GET", _) => {
                let mut r = self.agent.get(&url);
                if let Some(b) = &bearer {
                    r = r.header("authorization", b);
                }
                r.call()
            }
            ("DELETE", _) => {
                let mut r = self.agent.delete(&url);
                if let Some(b) = &bearer {
                    r = r.header("authorization", b);
                }
                r.call()
            }
            ("POST", body) => {
                let mut r = self.agent.post(&url);
                if let Some(b) = &bearer {
                    r = r.header("authorization", b);
                }
                match body {
                    Some(b) => r.header("content-type", "application/json").send(b),
                    None => r.send_empty(),
                }
            }
            _ => panic!("unsupported method {method}"),
        };
        let mut res = res.unwrap_or_else(|e| panic!("{method} {path}: {e}"));
        let status = res.status().as_u16();
        let text = res
            .body_mut()
            .with_config()
            .limit(64 * 1024 * 1024)
            .read_to_string()
            .unwrap_or_default();
        let value = if text.is_empty() {
            Value::Null
        } else {
            serde_json::from_str(&text).unwrap_or(Value::String(text))
        };
        (status, value)
    }

    /// GET returning status and JSON.
    pub fn get(&self, path: &str) -> (u16, Value) {
        self.raw("GET", path, None)
    }

    /// POST of a JSON value returning status and JSON.
    pub fn post(&self, path: &str, body: &Value) -> (u16, Value) {
        self.raw("POST", path, Some(body.to_string().as_bytes()))
    }

    /// DELETE returning status and JSON.
    pub fn delete(&self, path: &str) -> (u16, Value) {
        self.raw("DELETE", path, None)
    }
}

/// Spawns `command` (quiet logs, stdout piped) and reads its first line, which must start with
/// `prefix`; returns the child, its stdout for the lines after, and the rest of that line.
fn spawn_listening(mut command: Command, prefix: &str) -> (Child, BufReader<ChildStdout>, String) {
    let mut child = command
        .env("RUST_LOG", "warn")
        .stdout(Stdio::piped())
        .stderr(Stdio::inherit())
        .spawn()
        .unwrap_or_else(|e| panic!("start {command:?}: {e}"));
    let mut stdout = BufReader::new(child.stdout.take().expect("piped stdout"));
    let mut line = String::new();
    stdout
        .read_line(&mut line)
        .expect("read the listening line");
    let rest = line
        .trim()
        .strip_prefix(prefix)
        .unwrap_or_else(|| panic!("unexpected first line {line:?}"))
        .to_owned();
    (child, stdout, rest)
}

/// A reference driver process (`grasplab driver --sim`), killed when dropped.
pub struct Driver {
    child: Child,
    /// Its URL, `ws://127.0.0.1:PORT`.
    pub url: String,
}

impl Driver {
    /// Starts `grasplab driver --sim --scene SCENE --bind ADDR` and waits for its listening
    /// line (`ADDR` with port 0 picks a free port).
    pub fn start(scene: &str, addr: &str) -> Self {
        Self::start_with(scene, addr, &[])
    }

    /// Like [`start`](Self::start), with more `driver` options (e.g. `--operator-reward`).
    pub fn start_with(scene: &str, addr: &str, options: &[&str]) -> Self {
        let mut command = Command::new(binary());
        command
            .args(["driver", "--sim", "--scene", scene, "--bind", addr])
            .args(options);
        let (child, mut stdout, url) = spawn_listening(command, "grasplab driver listening on ");
        std::thread::spawn(move || std::io::copy(&mut stdout, &mut std::io::sink()));
        Self { child, url }
    }

    /// The `HOST:PORT` it listens on.
    pub fn addr(&self) -> &str {
        self.url.strip_prefix("ws://").unwrap_or(&self.url)
    }

    /// Kills the process with SIGKILL and waits for it to end.
    pub fn kill(mut self) {
        self.child.kill().expect("kill driver");
        self.child.wait().expect("reap driver");
    }
}

impl Drop for Driver {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// An answer read off the wire by [`Server::exchange`].
#[derive(Debug)]
pub struct Answer {
    /// The status code.
    pub status: u16,
    /// The `Content-Type` header, empty when there is none.
    pub content_type: String,
    /// The body as JSON, `Null` when it is empty or not JSON.
    pub body: Value,
}

impl Server {
    /// Sends one request exactly as given over a fresh connection — any method, only the given
    /// headers (plus `Host`, `Connection: close` and, unless `headers` has a `Transfer-Encoding`
    /// or `Content-Length`, the body's length) and the body's bytes — and reads the answer. A
    /// body the server refuses before reading it all may be cut short; the answer still counts.
    pub fn exchange(
        &self,
        method: &str,
        path: &str,
        headers: &[(&str, &str)],
        body: &[u8],
    ) -> Answer {
        let mut stream = std::net::TcpStream::connect(self.addr()).expect("connect");
        stream
            .set_read_timeout(Some(Duration::from_secs(60)))
            .expect("read timeout");
        let mut head = format!(
            "{method} {path} HTTP/1.1\r\nHost: {}\r\nConnection: close\r\n",
            self.addr()
        );
        let framed = headers.iter().any(|(k, _)| {
            k.eq_ignore_ascii_case("transfer-encoding") || k.eq_ignore_ascii_case("content-length")
        });
        if !framed && (!body.is_empty() || method == "POST") {
            head.push_str(&format!("Content-Length: {}\r\n", body.len()));
        }
        for (k, v) in headers {
            head.push_str(&format!("{k}: {v}\r\n"));
        }
        head.push_str("\r\n");
        let mut writer = stream.try_clone().expect("clone the stream");
        let body = body.to_vec();
        // Written on a thread of its own: the server may answer (and close) before it has read
        // everything, and the answer must be read while the rest is still being sent.
        let sender = std::thread::spawn(move || {
            let _ = writer.write_all(head.as_bytes());
            let _ = writer.write_all(&body);
        });
        let mut raw = Vec::new();
        let mut chunk = [0u8; 16 * 1024];
        loop {
            match stream.read(&mut chunk) {
                Ok(0) => break,
                Ok(n) => raw.extend_from_slice(&chunk[..n]),
                Err(e) if raw.is_empty() => panic!("{method} {path}: no answer: {e}"),
                Err(_) => break,
            }
        }
        let _ = stream.shutdown(std::net::Shutdown::Both);
        let _ = sender.join();
        parse_answer(&raw).unwrap_or_else(|| {
            panic!(
                "{method} {path}: unreadable answer {:?}",
                String::from_utf8_lossy(&raw[..raw.len().min(200)])
            )
        })
    }
}

fn parse_answer(raw: &[u8]) -> Option<Answer> {
    let end = raw.windows(4).position(|w| w == b"\r\n\r\n")?;
    let head = std::str::from_utf8(&raw[..end]).ok()?;
    let mut lines = head.split("\r\n");
    let status = lines.next()?.split(' ').nth(1)?.parse().ok()?;
    let mut content_type = String::new();
    let mut chunked = false;
    for line in lines {
        let (k, v) = line.split_once(':')?;
        if k.eq_ignore_ascii_case("content-type") {
            content_type = v.trim().to_owned();
        }
        if k.eq_ignore_ascii_case("transfer-encoding") && v.trim().eq_ignore_ascii_case("chunked") {
            chunked = true;
        }
    }
    let mut body = raw[end + 4..].to_vec();
    if chunked {
        let mut out = Vec::new();
        let mut rest = &body[..];
        while let Some(eol) = rest.windows(2).position(|w| w == b"\r\n") {
            let size =
                usize::from_str_radix(std::str::from_utf8(&rest[..eol]).ok()?.trim(), 16).ok()?;
            if size == 0 {
                break;
            }
            let start = eol + 2;
            out.extend_from_slice(rest.get(start..start + size)?);
            rest = rest.get(start + size + 2..)?;
        }
        body = out;
    }
    Some(Answer {
        status,
        content_type,
        body: serde_json::from_slice(&body).unwrap_or(Value::Null),
    })
}

impl Drop for Server {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}
