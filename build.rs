//! Build-time settings:
//! * `GTAB_GIT_COMMIT` for `gtab --version`: the commit the program was built from (with
//!   `-dirty` for uncommitted changes), or `unknown` outside a git checkout or without git;
//! * an ELF SONAME for the shared library (cdylib), so that hosts linking `-lgtab` record
//!   `libgtab.so.<ABI>` and keep working across compatible upgrades: `libgtab.so.<major>` from
//!   1.0 on, `libgtab.so.0.<minor>` before (a 0.x minor release may change the ABI).

use std::process::Command;

fn git(args: &[&str]) -> Option<String> {
    let out = Command::new("git").args(args).output().ok()?;
    if !out.status.success() {
        return None;
    }
    let s = String::from_utf8(out.stdout).ok()?.trim().to_string();
    (!s.is_empty()).then_some(s)
}

fn main() {
    let commit = git(&["rev-parse", "--short=12", "HEAD"]).map(|c| {
        let dirty = git(&["status", "--porcelain", "--untracked-files=no"]).is_some();
        if dirty { format!("{c}-dirty") } else { c }
    });
    println!(
        "cargo:rustc-env=GTAB_GIT_COMMIT={}",
        commit.as_deref().unwrap_or("unknown")
    );
    // Built again when HEAD moves (a commit, a checkout); the dirty flag is as of that build.
    // (only files that exist: a missing one would run this script at every build)
    let mut watch = vec![git(&["rev-parse", "--git-path", "HEAD"])];
    if let Some(r) = git(&["symbolic-ref", "-q", "HEAD"]) {
        watch.push(git(&["rev-parse", "--git-path", &r]));
    }
    for p in watch.into_iter().flatten() {
        if std::path::Path::new(&p).exists() {
            println!("cargo:rerun-if-changed={p}");
        }
    }
    println!("cargo:rerun-if-changed=build.rs");
    if std::env::var("CARGO_CFG_TARGET_OS").as_deref() == Ok("linux") {
        let major = std::env::var("CARGO_PKG_VERSION_MAJOR").unwrap_or_default();
        let minor = std::env::var("CARGO_PKG_VERSION_MINOR").unwrap_or_default();
        let abi = if major == "0" {
            format!("0.{minor}")
        } else {
            major
        };
        println!("cargo:rustc-cdylib-link-arg=-Wl,-soname,libgtab.so.{abi}");
    }
}
