//! Gives the shared library (cdylib) an ELF SONAME, so that hosts linking `-lgtab` record
//! `libgtab.so.<ABI>` and keep working across compatible upgrades: `libgtab.so.<major>` from
//! 1.0 on, `libgtab.so.0.<minor>` before (a 0.x minor release may change the ABI).

fn main() {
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
