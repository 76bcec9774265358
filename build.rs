//! Build script: with the `embree` feature, bindgen over <embree3/rtcore.h>
//! (Debian's libembree-dev, Embree 3.13) into `$OUT_DIR/embree3.rs`, linked
//! against libembree3. A missing header or libclang stops the build with the
//! exact Debian packages to install.

fn main() {
    println!("cargo:rerun-if-changed=build.rs");
    #[cfg(feature = "embree")]
    embree::generate();
}

#[cfg(feature = "embree")]
mod embree {
    use std::path::{Path, PathBuf};

    const PACKAGES: &str = "apt-get install -y libembree-dev libclang-dev";

    fn fail(what: &str) -> ! {
        eprintln!("error: {what}");
        eprintln!(
            "The `embree` feature (on by default) needs Embree 3 and libclang; install them with:"
        );
        eprintln!("    {PACKAGES}");
        eprintln!(
            "(./dev run and ./dev test do this themselves), or build with --no-default-features."
        );
        println!("cargo:warning={what}; install with: {PACKAGES}");
        std::process::exit(1);
    }

    fn find_header() -> Option<PathBuf> {
        let mut dirs: Vec<PathBuf> = vec!["/usr/include".into(), "/usr/local/include".into()];
        if let Ok(d) = std::env::var("EMBREE_INCLUDE_DIR") {
            dirs.insert(0, d.into());
        }
        dirs.into_iter()
            .map(|d| d.join("embree3/rtcore.h"))
            .find(|p| p.exists())
    }

    fn have_libclang() -> bool {
        if std::env::var_os("LIBCLANG_PATH").is_some() {
            return true;
        }
        let mut dirs: Vec<PathBuf> = vec![
            "/usr/lib/x86_64-linux-gnu".into(),
            "/usr/lib/aarch64-linux-gnu".into(),
            "/usr/lib".into(),
        ];
        if let Ok(rd) = std::fs::read_dir("/usr/lib") {
            dirs.extend(
                rd.flatten()
                    .map(|e| e.path().join("lib"))
                    .filter(|p| p.to_string_lossy().contains("llvm")),
            );
        }
        dirs.iter().any(|d| {
            std::fs::read_dir(d).is_ok_and(|rd| {
                rd.flatten().any(|e| {
                    e.file_name().to_string_lossy().starts_with("libclang")
                        && e.file_name().to_string_lossy().contains(".so")
                })
            })
        })
    }

    pub fn generate() {
        println!("cargo:rerun-if-env-changed=EMBREE_INCLUDE_DIR");
        println!("cargo:rerun-if-env-changed=LIBCLANG_PATH");
        let Some(header) = find_header() else {
            fail("the Embree 3 header <embree3/rtcore.h> was not found");
        };
        if !have_libclang() {
            fail("libclang (needed by bindgen) was not found");
        }
        let include = header
            .parent()
            .and_then(Path::parent)
            .map(Path::to_path_buf)
            .unwrap_or_default();
        println!("cargo:rerun-if-changed={}", header.display());
        println!("cargo:rustc-link-lib=embree3");
        let bindings = bindgen::Builder::default()
            .header(header.to_string_lossy())
            .clang_arg(format!("-I{}", include.display()))
            .allowlist_function("rtc.*")
            .allowlist_type("RTC.*")
            .allowlist_var("RTC.*")
            .rustified_enum("RTC(Error|DeviceProperty)")
            .derive_default(true)
            .layout_tests(false)
            .generate();
        let bindings = match bindings {
            Ok(b) => b,
            Err(e) => fail(&format!("bindgen could not read <embree3/rtcore.h>: {e}")),
        };
        let out = PathBuf::from(std::env::var("OUT_DIR").unwrap_or_else(|_| ".".into()))
            .join("embree3.rs");
        if let Err(e) = bindings.write_to_file(&out) {
            fail(&format!("cannot write {}: {e}", out.display()));
        }
    }
}
