//! The C library as hosts get it: `capi/install.sh` builds the slim library
//! (`--no-default-features --features parallel`) and installs libgtab.so with its SONAME,
//! libgtab.a, gtab.pc and the CMake package; the C example builds through
//! `pkg-config --cflags --libs gtab` and through CMake's `find_package(gtab)` and prints what the
//! Rust API predicts.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn have(tool: &str) -> bool {
    Command::new(tool).arg("--version").output().is_ok()
}

fn require(tool: &str) -> bool {
    if have(tool) {
        return true;
    }
    // CI installs them (.ci/run); a developer machine without them is told so.
    assert!(std::env::var_os("CI").is_none(), "{tool} is required in CI");
    eprintln!("skipping: {tool} is not installed (`apt-get install {tool}`)");
    false
}

fn run(cmd: &mut Command) -> String {
    let out = cmd.output().unwrap();
    assert!(
        out.status.success(),
        "{cmd:?} failed:\n{}\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}

/// The installed prefix, made once per test binary. The slim build gets its own target
/// directory below this test's, so that it neither waits on nor replaces the test build's
/// libgtab.a.
fn prefix() -> &'static Path {
    static PREFIX: OnceLock<(tempfile::TempDir, PathBuf)> = OnceLock::new();
    &PREFIX
        .get_or_init(|| {
            let exe = std::env::current_exe().unwrap();
            let target = exe.ancestors().nth(3).unwrap().join("capi-slim");
            let dir = tempfile::tempdir().unwrap();
            let prefix = dir.path().join("usr");
            run(Command::new("bash")
                .arg(root().join("capi/install.sh"))
                .arg("--prefix")
                .arg(&prefix)
                .env("CARGO_TARGET_DIR", &target)
                .env(
                    "CARGO",
                    std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into()),
                ));
            (dir, prefix)
        })
        .1
}

fn value(out: &str, key: &str) -> String {
    out.lines()
        .find_map(|l| l.strip_prefix(&format!("{key} ")))
        .unwrap_or_else(|| panic!("no `{key}` line in:\n{out}"))
        .trim()
        .to_string()
}

/// The example's t_br against the Rust API, its thread control, and its version.
fn check_example(out: &str) {
    let t = gtab::model::paper_turbulence(64.0).unwrap();
    let case = gtab::model::paper_case(20.0, 8e-19, t).unwrap();
    let p = gtab::model::predict(&case, &gtab::model::Coefficients::default());
    let t_br: f64 = value(out, "t_br").parse().unwrap();
    assert!(
        (t_br / p.t_br.unwrap() - 1.0).abs() < 1e-14,
        "{t_br} vs {p:?}"
    );
    assert_eq!(value(out, "threads"), "1");
    assert_eq!(value(out, "gtab"), gtab::VERSION);
}

fn soname() -> String {
    let major = env!("CARGO_PKG_VERSION_MAJOR");
    if major == "0" {
        format!("libgtab.so.0.{}", env!("CARGO_PKG_VERSION_MINOR"))
    } else {
        format!("libgtab.so.{major}")
    }
}

#[test]
fn installed_tree_has_the_soname_static_library_and_package_files() {
    let lib = prefix().join("lib");
    for f in [
        "libgtab.a",
        "libgtab.so",
        "pkgconfig/gtab.pc",
        "cmake/gtab/gtabConfig.cmake",
        "cmake/gtab/gtabConfigVersion.cmake",
    ] {
        assert!(lib.join(f).exists(), "{f} not installed under {lib:?}");
    }
    for h in ["gtab.h", "gtab.hpp", "gtab.f90"] {
        assert!(prefix().join("include").join(h).exists(), "{h}");
    }
    assert_eq!(
        std::fs::read_link(lib.join("libgtab.so")).unwrap(),
        Path::new(&soname())
    );
    if have("readelf") {
        let dynamic = run(Command::new("readelf")
            .arg("-d")
            .arg(lib.join("libgtab.so")));
        assert!(
            dynamic.contains(&format!("Library soname: [{}]", soname())),
            "{dynamic}"
        );
    }
    // The slim library: the model and the C ABI only, well under the full build's size.
    let size = std::fs::metadata(lib.join("libgtab.a")).unwrap().len();
    assert!(size < 60_000_000, "libgtab.a is {size} bytes");
}

#[test]
fn c_example_builds_through_pkg_config() {
    if !require("pkg-config") || !require("cc") {
        return;
    }
    let pc_path = prefix().join("lib/pkgconfig");
    let flags = run(Command::new("pkg-config")
        .args(["--cflags", "--libs", "gtab"])
        .env("PKG_CONFIG_PATH", &pc_path));
    assert!(flags.contains("-lgtab"), "{flags}");
    let dir = tempfile::tempdir().unwrap();
    let exe = dir.path().join("predict");
    run(Command::new("cc")
        .arg(root().join("examples/c/predict.c"))
        .args(flags.split_whitespace())
        .args(["-lm", "-o"])
        .arg(&exe));
    if have("readelf") {
        let needed = run(Command::new("readelf").arg("-d").arg(&exe));
        assert!(
            needed.contains(&format!("Shared library: [{}]", soname())),
            "the program records the SONAME: {needed}"
        );
    }
    let out = run(Command::new(&exe).env("LD_LIBRARY_PATH", prefix().join("lib")));
    check_example(&out);
}

#[test]
fn c_example_builds_through_cmake_find_package() {
    if !require("cmake") || !require("cc") {
        return;
    }
    let build = tempfile::tempdir().unwrap();
    run(Command::new("cmake")
        .arg("-S")
        .arg(root().join("examples/c"))
        .arg("-B")
        .arg(build.path())
        .arg(format!("-DCMAKE_PREFIX_PATH={}", prefix().display()))
        .arg("-DCMAKE_BUILD_TYPE=Release"));
    run(Command::new("cmake").arg("--build").arg(build.path()));
    // CMake gives the shared build an RPATH to the imported library.
    let out = run(&mut Command::new(build.path().join("predict")));
    check_example(&out);
    let out = run(&mut Command::new(build.path().join("predict_static")));
    check_example(&out);
}
