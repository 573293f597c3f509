//! include/gtab.h is what cbindgen makes of src/capi.rs; `GTAB_BLESS=1` rewrites it.

#[test]
fn header_is_current() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let config = cbindgen::Config::from_file(root.join("cbindgen.toml")).unwrap();
    let mut generated = Vec::new();
    cbindgen::Builder::new()
        .with_config(config)
        .with_src(root.join("src/capi.rs"))
        .generate()
        .expect("cbindgen failed on src/capi.rs")
        .write(&mut generated);
    let generated = String::from_utf8(generated).unwrap();
    let path = root.join("include/gtab.h");
    if std::env::var_os("GTAB_BLESS").is_some() {
        std::fs::write(&path, &generated).unwrap();
    }
    let on_disk = std::fs::read_to_string(&path).unwrap_or_default();
    assert!(
        on_disk == generated,
        "include/gtab.h is out of date with src/capi.rs: run `GTAB_BLESS=1 cargo test --test capi_header`"
    );
}
