//! A real headless browser for the dashboard tests: Debian's `chromium` driven over WebDriver by a
//! `chromedriver` child process, with blocking helpers that wait on selectors and save screenshots.
//!
//! The tests stay synchronous like the rest of api-tests: the browser owns a small tokio runtime
//! and every WebDriver command is run to completion on it. Elements are looked up again by CSS
//! selector for every command, because the dashboard re-renders and an old reference goes stale.

use std::net::{Ipv4Addr, TcpListener};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use fantoccini::{Client, ClientBuilder, Locator};
use serde_json::{Value, json};

/// How long a wait for the page gives up after unless told otherwise: long enough for a grasp
/// trial on the box scene (a few seconds) on a busy 2-core machine.
pub const WAIT: Duration = Duration::from_secs(60);

/// How often a wait re-reads the page.
const POLL: Duration = Duration::from_millis(100);

/// The browser window, px: the size the dashboard must be readable at (issue 12).
pub const WINDOW: (u32, u32) = (1280, 800);

/// Where screenshots and the chromedriver log of a test group go:
/// `$GRASPLAB_TEST_ARTIFACTS/<group>`, or `<target dir>/test-artifacts/<group>` (the target
/// directory is the one the test executable was built into, `$CARGO_TARGET_DIR` when set).
pub fn artifacts_dir(group: &str) -> PathBuf {
    let root = match std::env::var_os("GRASPLAB_TEST_ARTIFACTS") {
        Some(dir) => PathBuf::from(dir),
        None => {
            // Test executables live in <target>/<profile>/deps.
            let exe = std::env::current_exe().expect("test executable path");
            exe.ancestors()
                .nth(3)
                .expect("<target>/<profile>/deps/<test>")
                .join("test-artifacts")
        }
    };
    let dir = root.join(group);
    std::fs::create_dir_all(&dir)
        .unwrap_or_else(|e| panic!("cannot create artifacts dir {}: {e}", dir.display()));
    dir
}

/// Finds `name` on `PATH`.
fn on_path(name: &str) -> Option<PathBuf> {
    std::env::split_paths(&std::env::var_os("PATH")?)
        .map(|dir| dir.join(name))
        .find(|p| p.is_file())
}

/// A loopback port nobody listens on right now.
fn free_port() -> u16 {
    TcpListener::bind((Ipv4Addr::LOCALHOST, 0))
        .and_then(|l| l.local_addr())
        .expect("a free loopback port")
        .port()
}

/// A headless chromium session, with its chromedriver and a fresh profile; both end on drop.
pub struct Browser {
    rt: tokio::runtime::Runtime,
    client: Option<Client>,
    driver: Child,
    /// The fresh `--user-data-dir`, removed on drop.
    _profile: tempfile::TempDir,
    artifacts: PathBuf,
}

impl Browser {
    /// Starts chromedriver on a free port and a headless chromium through it, with the flags of
    /// DESIGN.md ("Browser tests") and a 1280×800 window. Screenshots go to
    /// [`artifacts_dir`]`(group)`. Panics with what to install when chromium or chromedriver is
    /// missing: these tests need a real browser and are never skipped.
    pub fn start(group: &str) -> Self {
        let missing = "is not on PATH: the dashboard tests need Debian's `chromium` and \
                       `chromium-driver` packages (`apt-get install --no-install-recommends \
                       chromium chromium-driver`, which .ci/run does)";
        let chromium = std::env::var_os("GRASPLAB_CHROMIUM")
            .map(PathBuf::from)
            .or_else(|| on_path("chromium"))
            .unwrap_or_else(|| panic!("chromium {missing}"));
        let chromedriver = std::env::var_os("GRASPLAB_CHROMEDRIVER")
            .map(PathBuf::from)
            .or_else(|| on_path("chromedriver"))
            .unwrap_or_else(|| panic!("chromedriver {missing}"));
        let artifacts = artifacts_dir(group);
        let log = artifacts.join("chromedriver.log");
        let rt = tokio::runtime::Builder::new_multi_thread()
            .worker_threads(1)
            .enable_all()
            .build()
            .expect("tokio runtime for the WebDriver client");
        let profile = tempfile::tempdir().expect("a fresh browser profile directory");

        // The port is free when probed; another process may take it before chromedriver binds,
        // so a driver that does not come up is retried on a new port.
        for attempt in 1..=3 {
            let port = free_port();
            let mut driver = Command::new(&chromedriver)
                .arg(format!("--port={port}"))
                .arg(format!("--log-path={}", log.display()))
                .stdin(Stdio::null())
                .stdout(Stdio::null())
                .stderr(Stdio::null())
                .spawn()
                .unwrap_or_else(|e| panic!("cannot start {}: {e}", chromedriver.display()));
            let url = format!("http://127.0.0.1:{port}");
            if !driver_ready(&url, &mut driver) {
                let _ = driver.kill();
                let _ = driver.wait();
                assert!(
                    attempt < 3,
                    "chromedriver did not come up on three ports; its log: {}",
                    log.display()
                );
                continue;
            }
            let client = rt
                .block_on(connect(&url, &chromium, profile.path()))
                .unwrap_or_else(|e| {
                    let _ = driver.kill();
                    panic!(
                        "chromedriver could not start {}: {e} (log: {})",
                        chromium.display(),
                        log.display()
                    )
                });
            let browser = Self {
                rt,
                client: Some(client),
                driver,
                _profile: profile,
                artifacts,
            };
            let (w, h) = WINDOW;
            browser
                .rt
                .block_on(browser.client().set_window_size(w, h))
                .expect("set the window size");
            return browser;
        }
        unreachable!("the loop returns or panics")
    }

    fn client(&self) -> &Client {
        self.client.as_ref().expect("a live WebDriver session")
    }

    /// The directory screenshots are saved to.
    pub fn artifacts(&self) -> &Path {
        &self.artifacts
    }

    /// Opens `url` and waits for the document to load.
    pub fn goto(&self, url: &str) {
        self.rt
            .block_on(self.client().goto(url))
            .unwrap_or_else(|e| panic!("open {url}: {e}"));
    }

    /// The address bar's URL.
    pub fn current_url(&self) -> String {
        self.rt
            .block_on(self.client().current_url())
            .expect("current URL")
            .to_string()
    }

    /// Runs `script` (a function body; `arguments[i]` are `args`) in the page and returns its
    /// value.
    pub fn js(&self, script: &str, args: Vec<Value>) -> Value {
        self.rt
            .block_on(self.client().execute(script, args))
            .unwrap_or_else(|e| panic!("script failed: {e}\n{script}"))
    }

    /// How many elements match `css` now.
    pub fn count(&self, css: &str) -> usize {
        self.js(
            "return document.querySelectorAll(arguments[0]).length;",
            vec![json!(css)],
        )
        .as_u64()
        .expect("a count") as usize
    }

    /// The attribute `name` of the first element matching `css` now (`None` without the element
    /// or the attribute).
    pub fn attr(&self, css: &str, name: &str) -> Option<String> {
        let v = self.js(
            "const e = document.querySelector(arguments[0]);\
             return e ? e.getAttribute(arguments[1]) : null;",
            vec![json!(css), json!(name)],
        );
        v.as_str().map(str::to_owned)
    }

    /// The values of attribute `name` over every element matching `css`, in document order.
    pub fn attrs(&self, css: &str, name: &str) -> Vec<Option<String>> {
        let v = self.js(
            "return Array.from(document.querySelectorAll(arguments[0]), \
             e => e.getAttribute(arguments[1]));",
            vec![json!(css), json!(name)],
        );
        v.as_array()
            .expect("an array")
            .iter()
            .map(|a| a.as_str().map(str::to_owned))
            .collect()
    }

    /// The rendered text of the first element matching `css` now (`None` without it).
    pub fn text(&self, css: &str) -> Option<String> {
        let v = self.js(
            "const e = document.querySelector(arguments[0]);\
             return e ? e.innerText : null;",
            vec![json!(css)],
        );
        v.as_str().map(str::to_owned)
    }

    /// Whether the first element matching `css` is shown (present, not hidden, with a box).
    pub fn is_displayed(&self, css: &str) -> bool {
        let found = self.rt.block_on(self.client().find_all(Locator::Css(css)));
        match found.ok().and_then(|all| all.into_iter().next()) {
            Some(e) => self.rt.block_on(e.is_displayed()).unwrap_or(false),
            None => false,
        }
    }

    /// Whether the first element matching `css` is enabled (a control a user can operate).
    pub fn is_enabled(&self, css: &str) -> bool {
        let found = self.rt.block_on(self.client().find_all(Locator::Css(css)));
        match found.ok().and_then(|all| all.into_iter().next()) {
            Some(e) => self.rt.block_on(e.is_enabled()).unwrap_or(false),
            None => false,
        }
    }

    /// Polls `probe` until it returns `Some` or `timeout` passes; on a timeout saves the
    /// screenshot `FAILED-<what>` and panics naming `what` and the last thing `seen` reported.
    pub fn wait_until<T>(
        &self,
        what: &str,
        timeout: Duration,
        mut probe: impl FnMut(&Self) -> Result<T, String>,
    ) -> T {
        let deadline = Instant::now() + timeout;
        loop {
            let seen = match probe(self) {
                Ok(v) => return v,
                Err(seen) => seen,
            };
            if Instant::now() >= deadline {
                let shot = self.screenshot(&format!("FAILED-{}", slug(what)));
                panic!(
                    "timed out after {timeout:?} waiting for {what}; last seen: {seen}\n\
                     page URL {}; screenshot {}",
                    self.current_url(),
                    shot.display()
                );
            }
            std::thread::sleep(POLL);
        }
    }

    /// Waits until an element matches `css`.
    pub fn wait_for(&self, css: &str) {
        self.wait_until(&format!("`{css}`"), WAIT, |b| {
            if b.count(css) > 0 {
                Ok(())
            } else {
                Err("no such element".into())
            }
        })
    }

    /// Waits until an element matches `css` and is shown.
    pub fn wait_displayed(&self, css: &str) {
        self.wait_until(&format!("`{css}` shown"), WAIT, |b| {
            if b.is_displayed(css) {
                Ok(())
            } else {
                Err(format!("{} matching, not shown", b.count(css)))
            }
        })
    }

    /// Waits until attribute `name` of the first element matching `css` satisfies `ok`
    /// (described by `want` in the failure message); returns its value.
    pub fn wait_attr(
        &self,
        css: &str,
        name: &str,
        want: &str,
        ok: impl Fn(&str) -> bool,
    ) -> String {
        self.wait_attr_for(css, name, want, WAIT, ok)
    }

    /// [`Self::wait_attr`] with its own timeout.
    pub fn wait_attr_for(
        &self,
        css: &str,
        name: &str,
        want: &str,
        timeout: Duration,
        ok: impl Fn(&str) -> bool,
    ) -> String {
        self.wait_until(&format!("`{css}` [{name}] {want}"), timeout, |b| {
            match b.attr(css, name) {
                Some(v) if ok(&v) => Ok(v),
                Some(v) => Err(format!("{name}={v:?}")),
                None if b.count(css) == 0 => Err("no such element".into()),
                None => Err(format!("no attribute {name}")),
            }
        })
    }

    /// Waits until attribute `name` of the first element matching `css` equals `value`.
    pub fn wait_attr_eq(&self, css: &str, name: &str, value: &str) {
        self.wait_attr(css, name, &format!("= {value:?}"), |v| v == value);
    }

    /// Waits until attribute `name` of `css` is an integer satisfying `ok`; returns it.
    pub fn wait_number(&self, css: &str, name: &str, want: &str, ok: impl Fn(u64) -> bool) -> u64 {
        let v = self.wait_attr(css, name, want, |v| v.trim().parse().is_ok_and(&ok));
        v.trim().parse().expect("checked above")
    }

    /// Waits until exactly `n` elements match `css`.
    pub fn wait_count(&self, css: &str, n: usize) {
        self.wait_until(&format!("{n} × `{css}`"), WAIT, |b| {
            let seen = b.count(css);
            if seen == n {
                Ok(())
            } else {
                Err(format!("{seen}"))
            }
        })
    }

    /// Waits for the first element matching `css`, then runs `act` on it.
    fn with_element<T>(
        &self,
        css: &str,
        act: impl AsyncFnOnce(fantoccini::elements::Element) -> Result<T, fantoccini::error::CmdError>,
    ) -> T {
        self.wait_for(css);
        self.rt
            .block_on(async {
                let e = self.client().find(Locator::Css(css)).await?;
                act(e).await
            })
            .unwrap_or_else(|e| {
                let shot = self.screenshot(&format!("FAILED-{}", slug(css)));
                panic!("acting on `{css}`: {e} (screenshot {})", shot.display())
            })
    }

    /// Clicks the first element matching `css` as a user would (after waiting for it).
    pub fn click(&self, css: &str) {
        self.with_element(css, async |e| e.click().await);
    }

    /// Clears the input matching `css` and types `text` into it, until the input holds `text`
    /// (chromedriver under load has dropped a keystroke: "40" arrived as "4").
    pub fn fill(&self, css: &str, text: &str) {
        for _ in 0..3 {
            let value = self.with_element(css, async |e| {
                e.clear().await?;
                e.send_keys(text).await?;
                e.prop("value").await
            });
            if value.as_deref() == Some(text) {
                return;
            }
        }
        let shot = self.screenshot(&format!("FAILED-fill-{}", slug(css)));
        panic!(
            "typing {text:?} into `{css}` did not take (screenshot {})",
            shot.display()
        );
    }

    /// Picks the option with value `value` in the select matching `css`.
    pub fn select(&self, css: &str, value: &str) {
        self.with_element(css, async |e| e.select_by_value(value).await);
    }

    /// Sets the checkbox matching `css` to `checked` by clicking it when it differs.
    pub fn set_checked(&self, css: &str, checked: bool) {
        let now = self.with_element(css, async |e| e.is_selected().await);
        if now != checked {
            self.click(css);
        }
    }

    /// Chooses the file at `path` in the file input matching `css` (what picking it in the file
    /// dialog or dropping it does: the input's `change` fires).
    pub fn choose_file(&self, css: &str, path: &Path) {
        let path = path
            .canonicalize()
            .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        let path = path.to_str().expect("a UTF-8 path").to_owned();
        self.with_element(css, async |e| e.send_keys(&path).await);
    }

    /// Scrolls the first element matching `css` to the middle of the window (after waiting for
    /// it), so the next screenshot shows it.
    pub fn scroll_to(&self, css: &str) {
        self.wait_for(css);
        self.js(
            "document.querySelector(arguments[0]).scrollIntoView({block: 'center'});",
            vec![json!(css)],
        );
    }

    /// Saves a PNG of the whole page, top to bottom (up to 3000 px), as `<artifacts>/<name>.png`
    /// by making the window as tall as the page for the shot; the window is 1280×800 again after.
    pub fn screenshot_page(&self, name: &str) -> PathBuf {
        let v = self.js(
            "window.scrollTo(0, 0);\
             return [document.documentElement.scrollHeight, window.outerHeight - window.innerHeight];",
            vec![],
        );
        let page = v[0].as_u64().unwrap_or(u64::from(WINDOW.1));
        let chrome = v[1].as_u64().unwrap_or(0);
        let tall = (page + chrome).clamp(u64::from(WINDOW.1), 3000) as u32;
        self.rt
            .block_on(self.client().set_window_size(WINDOW.0, tall))
            .expect("grow the window");
        // Charts follow the window's size on its resize event; give them a frame to redraw.
        std::thread::sleep(Duration::from_millis(500));
        let path = self.screenshot(name);
        self.rt
            .block_on(self.client().set_window_size(WINDOW.0, WINDOW.1))
            .expect("restore the window");
        path
    }

    /// Sets the window to `width` × `height` px (restore with [`WINDOW`]) and gives the page's
    /// resize handlers a moment to lay out again.
    pub fn resize(&self, width: u32, height: u32) {
        self.rt
            .block_on(self.client().set_window_size(width, height))
            .expect("resize the window");
        std::thread::sleep(Duration::from_millis(500));
    }

    /// How far the page is wider than the window, px (0: nothing sticks out sideways).
    pub fn horizontal_overflow(&self) -> i64 {
        self.js(
            "return document.documentElement.scrollWidth - document.documentElement.clientWidth;",
            vec![],
        )
        .as_i64()
        .unwrap_or(i64::MAX)
    }

    /// Saves a PNG of the window as `<artifacts>/<name>.png` and returns its path.
    pub fn screenshot(&self, name: &str) -> PathBuf {
        let png = self
            .rt
            .block_on(self.client().screenshot())
            .unwrap_or_else(|e| panic!("screenshot {name}: {e}"));
        let path = self.artifacts.join(format!("{name}.png"));
        std::fs::write(&path, png).unwrap_or_else(|e| panic!("write {}: {e}", path.display()));
        path
    }
}

impl Drop for Browser {
    fn drop(&mut self) {
        if let Some(client) = self.client.take() {
            // Ending the WebDriver session makes chromedriver end chromium and its helpers.
            let _ = self.rt.block_on(async {
                tokio::time::timeout(Duration::from_secs(10), client.close()).await
            });
        }
        let _ = self.driver.kill();
        let _ = self.driver.wait();
    }
}

/// Waits up to 20 s for chromedriver's `/status` to say it is ready; false if it exits first.
fn driver_ready(url: &str, driver: &mut Child) -> bool {
    let agent: ureq::Agent = ureq::Agent::config_builder()
        .http_status_as_error(false)
        .timeout_global(Some(Duration::from_secs(2)))
        .build()
        .into();
    let deadline = Instant::now() + Duration::from_secs(20);
    while Instant::now() < deadline {
        if let Ok(Some(_)) = driver.try_wait() {
            return false;
        }
        if let Ok(mut res) = agent.get(format!("{url}/status")).call() {
            let body: Value = res.body_mut().read_json().unwrap_or(Value::Null);
            if body["value"]["ready"] == true {
                return true;
            }
        }
        std::thread::sleep(POLL);
    }
    false
}

/// Opens a WebDriver session that starts `chromium` headless with a fresh profile.
async fn connect(
    driver: &str,
    chromium: &Path,
    profile: &Path,
) -> Result<Client, fantoccini::error::NewSessionError> {
    let (w, h) = WINDOW;
    let args = [
        "--headless".to_owned(),
        "--no-sandbox".to_owned(),
        "--disable-gpu".to_owned(),
        "--no-first-run".to_owned(),
        "--disable-background-networking".to_owned(),
        "--disable-component-update".to_owned(),
        "--disable-sync".to_owned(),
        format!("--user-data-dir={}", profile.display()),
        format!("--window-size={w},{h}"),
    ];
    let mut caps = serde_json::Map::new();
    caps.insert(
        "goog:chromeOptions".into(),
        json!({"binary": chromium.display().to_string(), "args": args}),
    );
    // The embedded Rerun viewer compiles and renders its 40 MB wasm on the page's renderer
    // thread with a software rasteriser; on a loaded 2-core machine that held even a one-line
    // script past WebDriver's default 30 s ("script timeout"). Give scripts and loads longer.
    caps.insert(
        "timeouts".into(),
        json!({"script": 120_000, "pageLoad": 300_000}),
    );
    ClientBuilder::new(hyper_util::client::legacy::connect::HttpConnector::new())
        .capabilities(caps)
        .connect(driver)
        .await
}

/// A file-name-safe form of `s`.
fn slug(s: &str) -> String {
    let mut out: String = s
        .chars()
        .map(|c| if c.is_ascii_alphanumeric() { c } else { '-' })
        .collect();
    out.truncate(80);
    out
}
