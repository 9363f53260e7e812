//! Builds the browser dashboard (`web/`, TypeScript + Vite) into `OUT_DIR/dashboard` and writes
//! the table of its files that `http::dashboard` embeds in the binary, so `cargo run -- serve`
//! and `cargo test` serve the whole dashboard with no second step.
//!
//! Cargo reruns this script only when a watched web input changes (the `rerun-if-changed` lines
//! below), so an ordinary Rust rebuild costs no npm time. Nothing here writes into a watched
//! path: `npm ci` fills `web/node_modules`, the generated API types go to `web/generated/`, the
//! bundle to `OUT_DIR` — otherwise every build would see a fresh mtime and run npm again.

use std::path::{Path, PathBuf};
use std::process::Command;

/// The web inputs whose change rebuilds the dashboard (directories are scanned recursively).
const WATCHED: &[&str] = &[
    "src",
    "index.html",
    "package.json",
    "package-lock.json",
    "vite.config.ts",
    "tsconfig.json",
];

fn main() {
    let manifest = PathBuf::from(std::env::var("CARGO_MANIFEST_DIR").expect("set by cargo"));
    let web = manifest.join("../web");
    for input in WATCHED {
        println!("cargo:rerun-if-changed={}", web.join(input).display());
    }
    let out = PathBuf::from(std::env::var("OUT_DIR").expect("set by cargo")).join("dashboard");

    if needs_install(&web) {
        npm(&web, &["ci", "--no-audit", "--no-fund"]);
    }
    let out_arg = out.to_str().expect("OUT_DIR is UTF-8").to_owned();
    npm(
        &web,
        &["run", "build", "--", "--outDir", &out_arg, "--emptyOutDir"],
    );
    write_asset_table(&out);
}

/// `npm ci` is needed when `node_modules` is missing or older than the lockfile (npm records the
/// installed tree in `node_modules/.package-lock.json`).
fn needs_install(web: &Path) -> bool {
    let installed = web.join("node_modules/.package-lock.json");
    let (Ok(installed), Ok(lock)) = (
        std::fs::metadata(&installed).and_then(|m| m.modified()),
        std::fs::metadata(web.join("package-lock.json")).and_then(|m| m.modified()),
    ) else {
        return true;
    };
    lock > installed
}

fn npm(web: &Path, args: &[&str]) {
    let status = Command::new("npm")
        .args(args)
        .current_dir(web)
        .status()
        .unwrap_or_else(|e| {
            panic!(
                "building the dashboard needs Node.js 20 and npm on PATH (`npm {}` in {} could \
                 not start: {e}); install them (e.g. `apt-get install nodejs npm`) and build again",
                args.join(" "),
                web.display()
            )
        });
    if !status.success() {
        panic!(
            "`npm {}` in {} failed ({status}); its output is above",
            args.join(" "),
            web.display()
        );
    }
}

/// Writes `OUT_DIR/dashboard_assets.rs`: a `&[(url path, bytes)]` table of every built file.
fn write_asset_table(dir: &Path) {
    let mut files = Vec::new();
    collect(dir, &mut files);
    files.sort();
    assert!(
        files.iter().any(|f| f.ends_with("index.html")),
        "the dashboard build wrote no index.html into {}",
        dir.display()
    );
    let mut table = String::from("&[\n");
    for file in &files {
        let rel = file.strip_prefix(dir).expect("under dir");
        let url = format!("/{}", rel.to_str().expect("UTF-8 asset names")).replace('\\', "/");
        table.push_str(&format!(
            "    ({url:?}, include_bytes!({:?})),\n",
            file.to_str().expect("UTF-8 path")
        ));
    }
    table.push(']');
    let target =
        PathBuf::from(std::env::var("OUT_DIR").expect("set by cargo")).join("dashboard_assets.rs");
    std::fs::write(&target, table).expect("writing the asset table");
}

fn collect(dir: &Path, files: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).expect("the dashboard build directory") {
        let path = entry.expect("a directory entry").path();
        if path.is_dir() {
            collect(&path, files);
        } else {
            files.push(path);
        }
    }
}
