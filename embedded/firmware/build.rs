//! Puts memory.x where cortex-m-rt's link.x finds it, links with link.x, and makes sure
//! the generated test data exists (scripts/embedded.sh writes it before building).

use std::path::{Path, PathBuf};
use std::{env, fs};

fn main() {
    let out = PathBuf::from(env::var_os("OUT_DIR").expect("cargo sets OUT_DIR"));
    fs::copy("memory.x", out.join("memory.x")).expect("copy memory.x");
    println!("cargo:rustc-link-search={}", out.display());
    println!("cargo:rustc-link-arg-bins=-Tlink.x");
    println!("cargo:rerun-if-changed=memory.x");
    for f in [
        "samples.bin",
        "expected-full.bin",
        "expected-reduced.bin",
        "expected-full-f64.bin",
        "expected-reduced-f64.bin",
    ] {
        let p = Path::new("../data").join(f);
        assert!(
            p.exists(),
            "{} is missing: generate the data first (`cargo gen` in embedded/, or scripts/embedded.sh)",
            p.display()
        );
        println!("cargo:rerun-if-changed={}", p.display());
    }
}
