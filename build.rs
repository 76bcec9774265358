//! Build script. The `embree` feature (bindgen over <embree3/rtcore.h>) hooks
//! in here; without it there is nothing to generate.

fn main() {
    println!("cargo:rerun-if-changed=build.rs");
}
