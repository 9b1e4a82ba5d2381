//! The checked-in C header is what cbindgen makes of the crate today: regenerated here and
//! compared byte for byte, so that a change of the interface without a new header fails.
//! `CLUTCH_BLESS_HEADER=1 cargo test -p clutch-observer-ffi --test header` writes the new
//! one instead.

use std::path::Path;

#[test]
fn the_header_is_up_to_date() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"));
    let config = cbindgen::Config::from_file(dir.join("cbindgen.toml")).expect("cbindgen.toml");
    let bindings = cbindgen::Builder::new()
        .with_crate(dir)
        .with_config(config)
        .generate()
        .expect("cbindgen cannot generate the header");
    let mut fresh = Vec::new();
    bindings.write(&mut fresh);
    let path = dir.join("include/clutch_observer.h");
    if std::env::var_os("CLUTCH_BLESS_HEADER").is_some() {
        std::fs::write(&path, &fresh).expect("write the header");
        return;
    }
    let checked_in = std::fs::read(&path).unwrap_or_default();
    if checked_in != fresh {
        let line = checked_in
            .split(|&b| b == b'\n')
            .zip(fresh.split(|&b| b == b'\n'))
            .position(|(a, b)| a != b)
            .map_or_else(|| "the end".to_owned(), |i| format!("line {}", i + 1));
        panic!(
            "{} is stale (first difference at {line}): regenerate it with \
             `CLUTCH_BLESS_HEADER=1 cargo test -p clutch-observer-ffi --test header` and review the diff",
            path.display()
        );
    }
}
