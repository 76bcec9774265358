//! The command line end to end: the trace contract, and bad input giving a
//! clear error and exit status 1, never a panic.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::atomic::{AtomicUsize, Ordering};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_ulpray"))
}

/// A fresh directory for one test.
fn temp_dir(name: &str) -> PathBuf {
    static N: AtomicUsize = AtomicUsize::new(0);
    let d = std::env::temp_dir().join(format!(
        "ulpray-cli-{}-{}-{name}",
        std::process::id(),
        N.fetch_add(1, Ordering::Relaxed)
    ));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The cells of the row of `judge --cases`' table that starts with
/// `start` (`| family | shape | program |`).
fn case_row(table: &str, start: &str) -> Vec<String> {
    table
        .lines()
        .find(|l| l.starts_with(start))
        .unwrap_or_else(|| panic!("no row {start} in {table}"))
        .trim_matches(|c| c == '|' || c == ' ')
        .split(" | ")
        .map(String::from)
        .collect()
}

/// The scene files (`.pbrt`) of `dir`, sorted: a `report --export`
/// family's cases.
fn pbrt_files(dir: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "pbrt"))
        .collect();
    v.sort();
    v
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    if let Some(parent) = p.parent() {
        std::fs::create_dir_all(parent).unwrap();
    }
    std::fs::write(&p, text).unwrap();
    p
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Runs and expects success, showing stderr if not; the output.
fn succeeds(cmd: &mut Command) -> Output {
    let o = cmd.output().unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    o
}

/// Runs and expects failure with status 1, a message containing `needle`, and no panic.
fn fails_with(cmd: &mut Command, needle: &str) {
    let o = cmd.output().unwrap();
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "stderr: {err}");
    assert!(err.contains(needle), "expected '{needle}' in: {err}");
    assert!(!err.contains("panicked"), "{err}");
}

/// `ulpray trace SCENE --rays RAYS --method M`, expected to succeed: per
/// ray, `(t, primitive)` for a hit, `None` for a miss.
fn traced(scene: &Path, rays: &Path, method: &str) -> Vec<Option<(f64, u32)>> {
    let o = succeeds(
        bin()
            .arg("trace")
            .arg(scene)
            .arg("--rays")
            .arg(rays)
            .args(["--method", method]),
    );
    stdout(&o)
        .lines()
        .skip(1)
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            (f[1] == "1").then(|| (f[2].parse().unwrap(), f[12].parse().unwrap()))
        })
        .collect()
}

/// The most ulps of `f32` that Embree's `t` may be from the exact `t` in
/// these tests. Embree picks its kernels by the processor, so its floats
/// are never asserted bit for bit: each is judged by the reference's
/// correctly rounded `t`. Measured: at most 2 ulps on every Embree ray of
/// this file, under each instruction set Embree can be pinned to on a
/// 2-core AMD EPYC (sse2, sse4.2, avx, avx2; `./dev test`, see
/// docs/reliability.md); the bound leaves room for kernels not measured
/// there (AVX-512).
const EMBREE_T_ULPS: u32 = 4;

/// Embree's answers judged by the exact ones: on every ray the same hit or
/// miss and primitive, and a `t` within [`EMBREE_T_ULPS`] of the exact `t`.
fn assert_embree_matches_exact(
    embree: &[Option<(f64, u32)>],
    exact: &[Option<(f64, u32)>],
    what: &str,
) {
    assert_eq!(embree.len(), exact.len(), "{what}");
    for (k, (e, x)) in embree.iter().zip(exact).enumerate() {
        match (e, x) {
            (None, None) => {}
            (Some((te, pe)), Some((tx, px))) => {
                assert_eq!(pe, px, "{what}: ray {k}: primitive");
                let ulps = ulpray::numeric::ulps_between(*te as f32, *tx as f32);
                // read by `cargo test --test cli embree -- --nocapture | grep ulps`
                println!("{what}: ray {k}: Embree's t {ulps} ulps from the exact");
                assert!(
                    ulps <= EMBREE_T_ULPS,
                    "{what}: ray {k}: t {te} is {ulps} ulps from the exact {tx}"
                );
            }
            _ => panic!("{what}: ray {k}: {e:?}, the exact answer {x:?}"),
        }
    }
}

const TRACE_SCENE: &str = r#"# a sphere, a disk under a mirror with ReverseOrientation, and a skipped curve
WorldBegin
Shape "sphere" "float radius" 1
AttributeBegin
  Translate 0 0 -3
  Shape "curve" "point P" [0 0 0 1 0 0 2 0 0 3 0 0]
AttributeEnd
AttributeBegin
  Translate 5 0 0
  ReverseOrientation
  Scale 1 -1 1
  Shape "disk" "float radius" [ 2 ]
AttributeEnd
WorldEnd
"#;

#[test]
fn trace_keeps_the_contract() {
    let d = temp_dir("trace");
    let scene = write(&d, "s.pbrt", TRACE_SCENE);
    let rays = write(
        &d,
        "r.csv",
        "ox,oy,oz,dx,dy,dz,tmax\n# a comment line\n0,0,-5,0,0,1,inf\n0,3,-5,0,0,1,inf\n0,0,-5,0,0,2,1.5\n5.5,0,4,0,0,-0.5,100\n0,0,-5,0,0,1,3.5\n",
    );
    let o = succeeds(bin().arg("trace").arg(&scene).arg("--rays").arg(&rays));
    let out = stdout(&o);
    let lines: Vec<&str> = out.lines().collect();
    assert_eq!(lines[0], "ray,hit,t,px,py,pz,nx,ny,nz,u,v,shape,prim");
    assert_eq!(lines.len(), 6);
    // the sphere from (0,0,-5) along +z: t = 4 at the pole (0,0,-1), n = -z,
    // u = 0 (phi = atan2(0, 0)), v = 0 (theta = pi at zmin)
    assert_eq!(lines[1], "0,1,4,0,0,-1,0,0,-1,0,0,1,0");
    // a miss: every field after `hit` empty
    assert_eq!(lines[2], "1,0,,,,,,,,,,,");
    // |d| = 2: t = 2 is within tmax 1.5? no: a miss
    assert_eq!(lines[3], "2,0,,,,,,,,,,,");
    // the disk is shape 3 (the skipped curve keeps number 2); t = 8 with |d| = 0.5;
    // +z, mirrored in y (one flip) and reversed (another): +z
    let f: Vec<&str> = lines[4].split(',').collect();
    assert_eq!(&f[..6], &["3", "1", "8", "5.5", "0", "0"]);
    assert_eq!(&f[6..9], &["0", "0", "1"]);
    assert_eq!(&f[11..], &["3", "0"]);
    // tmax 3.5 < 4: a miss
    assert_eq!(lines[5], "4,0,,,,,,,,,,,");
    assert!(
        stderr(&o).contains("skipped: Shape \"curve\""),
        "{}",
        stderr(&o)
    );
}

#[test]
fn trace_writes_to_a_file_and_every_method_agrees_on_easy_rays() {
    let d = temp_dir("methods");
    let scene = write(&d, "s.pbrt", TRACE_SCENE);
    let rays = write(&d, "r.csv", "ox,oy,oz,dx,dy,dz\n0.25,0.5,-5,0,0,1\n");
    let mut outs = Vec::new();
    for m in ["textbook", "qform", "geometric"] {
        let out = d.join(format!("{m}.csv"));
        succeeds(
            bin()
                .args(["trace"])
                .arg(&scene)
                .arg("--rays")
                .arg(&rays)
                .args(["--method", m, "-o"])
                .arg(&out),
        );
        outs.push(std::fs::read_to_string(out).unwrap());
    }
    let hit = |s: &str| {
        s.lines()
            .nth(1)
            .unwrap()
            .split(',')
            .take(2)
            .collect::<Vec<_>>()
            .join(",")
    };
    for o in &outs {
        assert_eq!(hit(o), "0,1");
    }
}

#[test]
fn include_is_relative_to_the_including_file() {
    let d = temp_dir("include");
    write(
        &d,
        "parts/inner.pbrt",
        "Shape \"sphere\" \"float radius\" [ 2 ]\n",
    );
    write(&d, "parts/mid.pbrt", "Include \"inner.pbrt\"\n");
    let scene = write(
        &d,
        "main.pbrt",
        "WorldBegin\nInclude \"parts/mid.pbrt\"\nWorldEnd\n",
    );
    let rays = write(&d, "r.csv", "ox,oy,oz,dx,dy,dz\n0,0,-5,0,0,1\n");
    let o = succeeds(bin().arg("trace").arg(&scene).arg("--rays").arg(&rays));
    assert_eq!(
        stdout(&o).lines().nth(1).unwrap(),
        "0,1,3,0,0,-2,0,0,-1,0,0,1,0"
    );
}

#[test]
fn bad_scenes_are_errors_with_positions() {
    let d = temp_dir("bad");
    let rays = write(&d, "r.csv", "ox,oy,oz,dx,dy,dz\n0,0,-5,0,0,1\n");
    let cases = [
        (
            "syntax.pbrt",
            "WorldBegin\nShape \"sphere\" \"float radius\" [ 1 \n",
            "syntax.pbrt:2:16: unclosed '['",
        ),
        (
            "type.pbrt",
            "WorldBegin\n  Shape \"sphere\" \"integer radius\" [ 1 ]\n",
            "type.pbrt:2:18: parameter 'radius' should be float",
        ),
        (
            "string.pbrt",
            "WorldBegin\nShape \"sphere\" \"float radius\" \"big\"\n",
            "string.pbrt:2:16: parameter \"float radius\" takes numbers",
        ),
        (
            "degenerate.pbrt",
            "WorldBegin\nShape \"sphere\" \"float radius\" [ 0 ]\n",
            "degenerate.pbrt:2:1: Shape \"sphere\": degenerate sphere",
        ),
        (
            "nan.pbrt",
            "WorldBegin\nShape \"cylinder\" \"float radius\" [ nan ]\n",
            "nan.pbrt:2:",
        ),
        (
            "directive.pbrt",
            "WorldBegin\nShpe \"sphere\"\n",
            "directive.pbrt:2:1: unknown directive 'Shpe'",
        ),
        (
            "include.pbrt",
            "WorldBegin\nInclude \"missing.pbrt\"\n",
            "include.pbrt:2:9: cannot read included file",
        ),
        (
            "singular.pbrt",
            "WorldBegin\nScale 0 1 1\nShape \"sphere\"\n",
            "singular.pbrt:3:1: Shape \"sphere\": the transform is singular",
        ),
        (
            "order.pbrt",
            "Shape \"sphere\"\n",
            "order.pbrt:1:1: Shape is only allowed between WorldBegin and WorldEnd",
        ),
        (
            "end.pbrt",
            "WorldBegin\nAttributeEnd\n",
            "end.pbrt:2:1: AttributeEnd without AttributeBegin",
        ),
        (
            "material.pbrt",
            "WorldBegin\nNamedMaterial \"nope\"\n",
            "material.pbrt:2:15: NamedMaterial \"nope\" was never defined",
        ),
        // a radius checked before the transform made it infinite: certified
        // missed, qform hit and the reference erred
        (
            "surfels.pbrt",
            "WorldBegin\nScale 2 2 2\nShape \"surfels\" \"point P\" [0 0 0] \"normal N\" [0 0 1] \"float radius\" [3.4e38]\n",
            "surfels.pbrt:3:54: Shape \"surfels\": invalid surfels: the radius is inf once transformed (the transform scales it by 2): it must be finite and positive",
        ),
        (
            "disc.pbrt",
            "WorldBegin\nShape \"surfels\" \"point P\" [3e38 0 0] \"normal N\" [0 0 1] \"float radius\" [1e38]\n",
            "point 0's disc reaches past the range of f32 once transformed",
        ),
        // an unclosed ObjectBegin was reported as an AttributeBegin
        (
            "object.pbrt",
            "WorldBegin\nObjectBegin \"b\"\nShape \"sphere\"\n",
            "object.pbrt:2:1: ObjectBegin \"b\" without ObjectEnd: the object is never defined",
        ),
        // options after WorldBegin were accepted without a word
        (
            "options.pbrt",
            "WorldBegin\nAccelerator \"bvh\" \"string splitmethod\" \"spatial\"\nShape \"sphere\"\n",
            "options.pbrt:2:1: Accelerator is only allowed before WorldBegin",
        ),
        // counts near i64::MAX: their sum wrapped and the slicing panicked
        (
            "nverts.pbrt",
            "WorldBegin\nShape \"catmullclark\" \"integer nverts\" [9223372036854775807 9223372036854775807 5] \"integer indices\" [0 1 2] \"point P\" [0 0 0 1 0 0 0 1 0]\n",
            "nverts.pbrt:2:22: Shape \"catmullclark\": \"nverts\" must give each face 3 or more vertices and sum to the 3 indices (it sums to 18446744073709551619)",
        ),
        // a depth whose count overflows u64 was said to make 0 triangles
        (
            "menger.pbrt",
            "WorldBegin\nShape \"menger\" \"integer depth\" [1000000000]\n",
            "menger.pbrt:2:16: Shape \"menger\": invalid menger: depth 1000000000 makes about 10^1301029996 triangles: at most depth 5",
        ),
        // P and Pw together: P was used and Pw ignored without a word
        (
            "pw.pbrt",
            "WorldBegin\nShape \"nurbs\" \"integer nu\" 2 \"integer nv\" 2 \"integer uorder\" 2 \"integer vorder\" 2 \"float uknots\" [0 0 1 1] \"float vknots\" [0 0 1 1] \"point P\" [0 0 0 1 0 0 0 1 0 1 1 0] \"float Pw\" [0 0 0 1 1 0 0 1 0 1 0 1 1 1 0 1]\n",
            "pw.pbrt:2:169: Shape \"nurbs\": gives both \"P\" and \"Pw\"",
        ),
    ];
    for (name, text, needle) in cases {
        let scene = write(&d, name, text);
        fails_with(
            bin().arg("trace").arg(&scene).arg("--rays").arg(&rays),
            needle,
        );
    }
    fails_with(
        bin()
            .arg("trace")
            .arg(d.join("none.pbrt"))
            .arg("--rays")
            .arg(&rays),
        "cannot read scene",
    );
    fails_with(
        bin().arg("render").arg(d.join("none.pbrt")),
        "cannot read scene",
    );
}

#[test]
fn bad_rays_are_errors_naming_the_line() {
    let d = temp_dir("rays");
    let scene = write(&d, "s.pbrt", TRACE_SCENE);
    let cases = [
        (
            "ox,oy,oz,dx,dy,dz\n0,0,-5,0,0,1\n0,nan,-5,0,0,1\n",
            "line 3: the origin",
        ),
        (
            "ox,oy,oz,dx,dy,dz\n0,0,-5,0,0,inf\n",
            "line 2: the direction",
        ),
        (
            "ox,oy,oz,dx,dy,dz\n0,0,-5,0,0,0\n",
            "line 2: the direction is zero",
        ),
        (
            "ox,oy,oz,dx,dy,dz\n# c\n0,0,-5,0,0\n",
            "line 3: expected 6 fields",
        ),
        ("ox,oy,oz,dx,dy,dz,tmax\n0,0,-5,0,0,1,nan\n", "line 2: tmax"),
        // one rule for every tmax that is not positive
        (
            "ox,oy,oz,dx,dy,dz,tmax\n0,0,-5,0,0,1,-1\n",
            "line 2: tmax -1 is not positive",
        ),
        (
            "ox,oy,oz,dx,dy,dz,tmax\n0,0,-5,0,0,1,1\n0,0,-5,0,0,1,0\n",
            "line 3: tmax 0 is not positive",
        ),
        (
            "ox,oy,oz,dx,dy,dz,tmax\n0,0,-5,0,0,1,-inf\n",
            "line 2: tmax -inf is not positive",
        ),
        ("x,y,z\n", "line 1: expected the header"),
        (
            "ox,oy,oz,dx,dy,dz\n0,zero,-5,0,0,1\n",
            "line 2: field 2 'zero' is not a number",
        ),
    ];
    for (i, (text, needle)) in cases.iter().enumerate() {
        let rays = write(&d, &format!("r{i}.csv"), text);
        fails_with(
            bin().arg("trace").arg(&scene).arg("--rays").arg(&rays),
            needle,
        );
    }
    fails_with(
        bin()
            .arg("trace")
            .arg(&scene)
            .arg("--rays")
            .arg(d.join("none.csv")),
        "cannot read rays",
    );
}

#[test]
fn unknown_methods_and_modes_are_usage_errors() {
    let o = bin()
        .args(["render", "--method", "magic"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("unknown method 'magic'"),
        "{}",
        stderr(&o)
    );
    let o = bin().args(["render", "--mode", "xray"]).output().unwrap();
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn render_default_scene_writes_a_png_and_a_summary() {
    let d = temp_dir("render");
    let out = d.join("default.png");
    let o = succeeds(
        bin()
            .args(["render", "--res", "64x36", "--spp", "1", "-o"])
            .arg(&out),
    );
    let text = stdout(&o);
    for needle in [
        "wrote",
        "resolution: 64x36",
        "rays traced:",
        "hits per shape",
        "hyperboloid",
        "time:",
    ] {
        assert!(text.contains(needle), "'{needle}' missing from {text}");
    }
    let bytes = std::fs::read(&out).unwrap();
    assert_eq!(&bytes[1..4], b"PNG");
}

/// `--adaptive` renders, says how many pixels it refined and writes the
/// samples map; settings with nothing to refine are errors.
#[test]
fn render_adaptive_refines_and_maps_its_samples() {
    let d = temp_dir("adaptive");
    let (out, map) = (d.join("a.png"), d.join("map.png"));
    let o = succeeds(
        bin()
            .args(["render", "--no-table", "--res", "64x36", "--adaptive"])
            .args(["--base-spp", "2", "--spp", "8", "-o"])
            .arg(&out)
            .arg("--samples-map")
            .arg(&map),
    );
    let text = stdout(&o);
    let line = text
        .lines()
        .find(|l| l.starts_with("adaptive by shape: "))
        .unwrap_or_else(|| panic!("no adaptive line in {text}"));
    let refined: u64 = line["adaptive by shape: ".len()..]
        .split(' ')
        .next()
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("{line}"));
    assert!(refined > 0 && refined < 64 * 36, "{line}");
    assert!(
        line.contains(&format!("{} camera rays", 64 * 36 * 2 + refined * 6)),
        "{line}"
    );
    for f in [&out, &map] {
        assert_eq!(&std::fs::read(f).unwrap()[1..4], b"PNG");
    }
    // the defaults refine: --spp is 4 times --base-spp (4)
    let o = succeeds(
        bin()
            .args(["render", "--no-table", "--res", "16x9", "--adaptive", "-o"])
            .arg(d.join("defaults.png")),
    );
    assert!(stdout(&o).contains("16x9, 16 spp"), "{}", stdout(&o));
    fails_with(
        bin().args(["render", "--res", "8x8", "--adaptive", "--spp", "4"]),
        "--spp must be above --base-spp",
    );
    fails_with(
        bin().args([
            "render",
            "--res",
            "8x8",
            "--adaptive",
            "--spp",
            "8",
            "--mode",
            "error",
        ]),
        "--adaptive samples the render modes",
    );
    let o = bin()
        .args(["render", "--res", "8x8", "--base-spp", "2"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("--adaptive"), "{}", stderr(&o));
    let o = bin()
        .args(["render", "--adaptive", "--adaptive-by", "colour"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("unknown edge key 'colour'"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn render_lists_what_a_real_scene_ignores() {
    let d = temp_dir("houdini");
    let scene =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/houdini/test_cylinder_caps.pbrt");
    let o = succeeds(
        bin()
            .arg("render")
            .arg(&scene)
            .args(["--res", "32x24", "--spp", "1", "-o"])
            .arg(d.join("c.png")),
    );
    let err = stderr(&o);
    for needle in [
        "ignored: LightSource \"infinite\"",
        "ignored: Texture \"checkerboard\"",
        "ignored: Sampler \"halton\"",
    ] {
        assert!(err.contains(needle), "'{needle}' missing from {err}");
    }
    // listed once, however often it occurs
    assert_eq!(err.matches("Integrator").count(), 1);
    for mode in ["normal", "depth", "shape", "uv"] {
        let o = bin()
            .arg("render")
            .arg(&scene)
            .args(["--res", "16x12", "--spp", "1", "--mode", mode, "-o"])
            .arg(d.join(format!("{mode}.png")))
            .output()
            .unwrap();
        assert!(o.status.success(), "{mode}: {}", stderr(&o));
    }
}

/// What a scene gives twice is noted once, at the one not used: a
/// parameter given twice (the last one is used, as pbrt-v3 does) and an
/// object defined twice (the last definition is used). Both were accepted
/// without a word.
#[test]
fn what_is_given_twice_is_noted() {
    let d = temp_dir("twice");
    let scene = write(
        &d,
        "twice.pbrt",
        "WorldBegin\nObjectBegin \"a\"\nShape \"sphere\"\nObjectEnd\nObjectBegin \"a\"\nShape \"sphere\" \"float radius\" 2\nObjectEnd\nShape \"sphere\" \"float radius\" 1 \"float radius\" 3\n",
    );
    let rays = write(&d, "r.csv", "ox,oy,oz,dx,dy,dz\n0,0,5,0,0,-1\n");
    let o = succeeds(bin().arg("trace").arg(&scene).arg("--rays").arg(&rays));
    let err = stderr(&o);
    for needle in [
        "ignored: \"float radius\" given twice (the last one is used) at",
        "twice.pbrt:8:16",
        "ignored: an earlier definition of object \"a\", replaced by this one at",
        "twice.pbrt:5:1",
    ] {
        assert!(err.contains(needle), "'{needle}' missing from {err}");
    }
    // the last radius, 3: hit at t = 2 from z = 5
    assert!(stdout(&o).contains("\n0,1,2,"), "{}", stdout(&o));
    // and nothing else is said about the first radius
    assert_eq!(err.matches("radius").count(), 1, "{err}");
    // a crease given twice
    let cc = write(
        &d,
        "crease.pbrt",
        "WorldBegin\nShape \"catmullclark\" \"integer nverts\" [4 4 4 4 4 4] \"integer indices\" [0 1 2 3 4 7 6 5 0 4 5 1 1 5 6 2 2 6 7 3 3 7 4 0] \"point P\" [0 0 0 1 0 0 1 1 0 0 1 0 0 0 1 1 0 1 1 1 1 0 1 1] \"integer creaseedges\" [0 1 1 0] \"float creaseweights\" [1 2]\n",
    );
    let o = succeeds(bin().arg("trace").arg(&cc).arg("--rays").arg(&rays));
    let err = stderr(&o);
    assert!(
        err.contains("ignored: an earlier weight of crease edge 1–0 of Shape \"catmullclark\" (given twice; the last is used) at"),
        "{err}"
    );
    // an index out of range is named in words, not as a Rust list
    let bad = write(
        &d,
        "crease-range.pbrt",
        "WorldBegin\nShape \"catmullclark\" \"integer nverts\" [4 4 4 4 4 4] \"integer indices\" [0 1 2 3 4 7 6 5 0 4 5 1 1 5 6 2 2 6 7 3 3 7 4 0] \"point P\" [0 0 0 1 0 0 1 1 0 0 1 0 0 0 1 1 0 1 1 1 1 0 1 1] \"integer creaseedges\" [0 9] \"float creaseweights\" [1]\n",
    );
    fails_with(
        bin().arg("trace").arg(&bad).arg("--rays").arg(&rays),
        "crease edge 0–9: index 9 is out of range for 8 vertices",
    );
}

/// The real scenes of tests/data (the pbrt-v3 killeroo, its mesh form, the
/// Houdini exports), as in ../shared/scenes.
const REAL_SCENES: [&str; 11] = [
    "houdini/test_circle.pbrt",
    "houdini/test_cone_caps.pbrt",
    "houdini/test_cylinder_caps.pbrt",
    "houdini/test_sphere_xformed.pbrt",
    "houdini/test_heightfield.pbrt",
    "houdini/test_loopsubdiv.pbrt",
    "houdini/test_nurbs.pbrt",
    "houdini/test_trianglemesh.pbrt",
    "houdini/test_trianglemesh_vtxN_vtxUV.pbrt",
    "pbrt-v3/killeroo-simple.pbrt",
    "derived/killeroo-simple-mesh.pbrt",
];

#[test]
fn every_real_scene_loads_and_lists_what_it_skips() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data");
    let d = temp_dir("real");
    for s in REAL_SCENES {
        let o = bin()
            .arg("render")
            .arg(root.join(s))
            .args(["--res", "16x12", "--spp", "1", "-o"])
            .arg(d.join("x.png"))
            .output()
            .unwrap();
        assert!(o.status.success(), "{s}: {}", stderr(&o));
        let err = stderr(&o);
        assert!(
            !err.contains("skipped: Shape \"trianglemesh\""),
            "{s}: {err}"
        );
        for ty in ["heightfield", "nurbs", "loopsubdiv"] {
            assert!(
                !err.contains(&format!("skipped: Shape \"{ty}\"")),
                "{s}: {err}"
            );
        }
    }
}

#[test]
fn trace_reference_keeps_the_contract_and_rounds_correctly() {
    let d = temp_dir("reference");
    let scene = write(&d, "s.pbrt", "WorldBegin\nShape \"sphere\"\nAttributeBegin\nTranslate 3 0 0\nShape \"cone\"\nAttributeEnd\n");
    let rays = write(
        &d,
        "r.csv",
        "ox,oy,oz,dx,dy,dz\n0.5,0,-5,0,0,1\n0,3,-5,0,0,1\n3.2,0,5,0,0,-1\n",
    );
    let o = succeeds(
        bin()
            .arg("trace")
            .arg(&scene)
            .arg("--rays")
            .arg(&rays)
            .args(["--method", "reference"]),
    );
    let out = stdout(&o);
    let lines: Vec<&str> = out.lines().collect();
    assert_eq!(lines[0], "ray,hit,t,px,py,pz,nx,ny,nz,u,v,shape,prim");
    // t = 5 − √3/2 and z = −√3/2, each the nearest f32; v = 1/6 exactly rounded
    assert_eq!(
        lines[1],
        "0,1,4.1339746,0.5,0,-0.8660254,0.5,0,-0.8660254,0,0.16666667,1,0"
    );
    assert_eq!(lines[2], "1,0,,,,,,,,,,,");
    // the cone at object x = f32(3.2) − 3 = 0.20000005: z = 1 − x
    let f: Vec<&str> = lines[3].split(',').collect();
    assert_eq!(&f[..6], &["2", "1", "4.2", "3.2", "0", "0.79999995"]);
    assert_eq!(&f[11..], &["2", "0"]);
}

#[test]
fn error_mode_and_report_run() {
    let d = temp_dir("error");
    let o = succeeds(
        bin()
            .args([
                "render", "--mode", "error", "--method", "textbook", "--res", "24x16", "-o",
            ])
            .arg(d.join("e.png")),
    );
    assert!(stdout(&o).contains("pixels compared"), "{}", stdout(&o));
    succeeds(
        bin()
            .args([
                "report",
                "--rays",
                "5",
                "--families",
                "random,grazing",
                "--out",
            ])
            .arg(d.join("rep")),
    );
    let md = std::fs::read_to_string(d.join("rep/report.md")).unwrap();
    assert!(
        md.contains("## random") && md.contains("## grazing") && md.contains("hearn-baker-qform")
    );
    let svg = std::fs::read_to_string(d.join("rep/random.svg")).unwrap();
    assert!(svg.starts_with("<svg") && svg.contains("qform"));
    fails_with(
        bin()
            .args(["report", "--families", "nope", "--out"])
            .arg(d.join("x")),
        "unknown family 'nope'",
    );
}

/// The report's figures, reproduced outside the library: export the cases,
/// trace them with an f32 method and with the reference, and compare the two
/// CSVs here, knowing nothing of the library's metrics code.
#[test]
fn report_figures_are_reproduced_through_trace() {
    use ulpray::verify::catalog::{Family, Kind};
    use ulpray::verify::report::pooled_stats;
    let d = temp_dir("export");
    let (rays, seed) = (40usize, 3u64);
    succeeds(
        bin()
            .args([
                "report",
                "--rays",
                &rays.to_string(),
                "--seed",
                &seed.to_string(),
                "--families",
                "random,far_origin",
                "--out",
            ])
            .arg(d.join("rep"))
            .arg("--export")
            .arg(d.join("cases")),
    );
    let rows = |out: &str| -> Vec<Option<f32>> {
        out.lines()
            .skip(1)
            .map(|l| {
                let f: Vec<&str> = l.split(',').collect();
                (f[1] == "1").then(|| f[2].parse().unwrap())
            })
            .collect()
    };
    let ulp = |x: f32| (f32::from_bits(x.abs().to_bits() + 1) - x.abs()) as f64;
    for (family, method) in [
        (Family::Random, "qform"),
        (Family::Random, "textbook"),
        (Family::FarOrigin, "qform"),
        (Family::FarOrigin, "hearn-baker-qform"),
    ] {
        let (mut errs, mut hit_miss) = (Vec::new(), 0usize);
        let fdir = d.join("cases").join(family.name());
        for scene in pbrt_files(&fdir) {
            let csv = scene.with_extension("csv");
            let run = |m: &str| {
                let o = succeeds(
                    bin()
                        .arg("trace")
                        .arg(&scene)
                        .arg("--rays")
                        .arg(&csv)
                        .args(["--method", m]),
                );
                rows(&stdout(&o))
            };
            let (got, exact) = (run(method), run("reference"));
            for (g, e) in got.iter().zip(&exact) {
                match (g, e) {
                    (Some(g), Some(e)) => errs.push((*g as f64 - *e as f64).abs() / ulp(*e)),
                    (None, None) => {}
                    _ => hit_miss += 1,
                }
            }
        }
        let m: ulpray::Method = method.parse().unwrap();
        let s = pooled_stats(family, &Kind::QUADRICS, m, rays, seed);
        assert_eq!(
            hit_miss,
            s.hit_miss,
            "{} {method}: hit/miss disagreements",
            family.name()
        );
        if s.disagreements() == 0 {
            errs.sort_by(f64::total_cmp);
            let p99 = errs[((0.99 * errs.len() as f64).ceil() as usize).max(1) - 1];
            // the CSV holds the exact t rounded to f32: at most half an ulp from the library's f64
            assert!(
                (p99 - s.t_ulps.p99).abs() <= 0.51,
                "{} {method}: p99 {p99} vs {}",
                family.name(),
                s.t_ulps.p99
            );
        }
    }
}

#[test]
fn render_with_the_reference_for_small_images() {
    let d = temp_dir("refrender");
    let o = succeeds(
        bin()
            .args([
                "render",
                "--method",
                "reference",
                "--res",
                "16x9",
                "--spp",
                "1",
                "--no-table",
                "-o",
            ])
            .arg(d.join("r.png")),
    );
    assert!(stdout(&o).contains("method reference"), "{}", stdout(&o));
    fails_with(
        bin()
            .args([
                "render",
                "--method",
                "reference",
                "--mode",
                "error",
                "--res",
                "8x8",
                "-o",
            ])
            .arg(d.join("e.png")),
        "pick an f32 --method",
    );
}

#[test]
fn plymesh_reads_ascii_and_binary_files() {
    let d = temp_dir("ply");
    let ascii = "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\nproperty float nx\nproperty float ny\nproperty float nz\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0 0 0 1\n1 0 0 0 0 1\n1 1 0 0 0 1\n0 1 0 0 0 1\n4 0 1 2 3\n";
    std::fs::write(d.join("quad.ply"), ascii).unwrap();
    // the same quad in binary little endian
    let mut bin_ply = b"ply\nformat binary_little_endian 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n".to_vec();
    for v in [[0f32, 0., 0.], [1., 0., 0.], [1., 1., 0.], [0., 1., 0.]] {
        for c in v {
            bin_ply.extend_from_slice(&c.to_le_bytes());
        }
    }
    bin_ply.push(4);
    for i in [0i32, 1, 2, 3] {
        bin_ply.extend_from_slice(&i.to_le_bytes());
    }
    std::fs::write(d.join("quad_bin.ply"), bin_ply).unwrap();
    let rays = write(
        &d,
        "r.csv",
        "ox,oy,oz,dx,dy,dz\n0.25,0.75,1,0,0,-1\n0.75,0.25,1,0,0,-1\n2,2,1,0,0,-1\n",
    );
    for file in ["quad.ply", "quad_bin.ply"] {
        let scene = write(
            &d,
            "s.pbrt",
            &format!("WorldBegin\nShape \"plymesh\" \"string filename\" \"{file}\"\n"),
        );
        let o = bin()
            .arg("trace")
            .arg(&scene)
            .arg("--rays")
            .arg(&rays)
            .args(["--method", "watertight"])
            .output()
            .unwrap();
        assert!(o.status.success(), "{file}: {}", stderr(&o));
        let out = stdout(&o);
        let l: Vec<&str> = out.lines().collect();
        // the quad is split into triangles 0 (0,1,2) and 1 (0,2,3)
        assert!(
            l[1].starts_with("0,1,1,0.25,0.75,0,0,0,1,") && l[1].ends_with(",1,1"),
            "{file}: {}",
            l[1]
        );
        assert!(
            l[2].starts_with("1,1,1,0.75,0.25,0,0,0,1,") && l[2].ends_with(",1,0"),
            "{file}: {}",
            l[2]
        );
        assert_eq!(l[3], "2,0,,,,,,,,,,,");
    }
}

#[test]
fn trace_through_embree_keeps_the_contract_and_lists_what_it_cannot_represent() {
    let d = temp_dir("embree");
    let scene = write(
        &d,
        "s.pbrt",
        "WorldBegin\nShape \"sphere\"\nAttributeBegin\nTranslate -5 0 0\nShape \"trianglemesh\" \"integer indices\" [0 1 2] \"point P\" [-1 -1 0 1 -1 0 0 1 0]\nAttributeEnd\nAttributeBegin\nTranslate 4 0 0\nShape \"cone\"\nAttributeEnd\n",
    );
    let rays = write(&d, "r.csv", "ox,oy,oz,dx,dy,dz\n0,0,-5,0,0,1\n-5,0,-10,0,0,1\n0.3,0.2,-5,0,0,1\n4,0,-5,0,0,1\n9,9,9,1,0,0\n");
    let mut outs = Vec::new();
    for m in ["embree", "embree-robust", "watertight"] {
        let o = bin()
            .arg("trace")
            .arg(&scene)
            .arg("--rays")
            .arg(&rays)
            .args(["--method", m])
            .output()
            .unwrap();
        assert!(o.status.success(), "{m}: {}", stderr(&o));
        if m.starts_with("embree") {
            assert!(
                stderr(&o).contains("embree: cannot represent shape 3 (cone)"),
                "{}",
                stderr(&o)
            );
        }
        outs.push(stdout(&o));
    }
    let l: Vec<&str> = outs[0].lines().collect();
    assert_eq!(l[0], "ray,hit,t,px,py,pz,nx,ny,nz,u,v,shape,prim");
    // the sphere's pole at t = 4 (Embree's t may differ in the last bits)
    let f: Vec<&str> = l[1].split(',').collect();
    assert_eq!((f[1], f[11], f[12]), ("1", "1", "0"));
    assert!((f[2].parse::<f32>().unwrap() - 4.0).abs() < 1e-5);
    // the triangle (moved to x = -5, in the plane z = 0): shape 2, prim 0, t = 10
    let f: Vec<&str> = l[2].split(',').collect();
    assert_eq!((f[1], f[11], f[12]), ("1", "2", "0"));
    assert!((f[2].parse::<f32>().unwrap() - 10.0).abs() < 1e-5);
    // judged by the exact answers, but on the cone's ray (3), which Embree
    // leaves out
    let exact = traced(&scene, &rays, "reference");
    let keep = |v: Vec<Option<(f64, u32)>>| [v[0], v[1], v[2], v[4]];
    for m in ["embree", "embree-robust"] {
        let got = keep(traced(&scene, &rays, m));
        assert_embree_matches_exact(&got, &keep(exact.clone()), m);
    }
    // the cone is not traced by Embree: a miss there, a hit for our own path
    assert_eq!(l[4], "3,0,,,,,,,,,,,");
    assert!(outs[2].lines().nth(4).unwrap().starts_with("3,1,"));
    assert_eq!(l[5], "4,0,,,,,,,,,,,");
    // Embree's triangle and sphere answers agree with ours on these rays up to rounding
    for (a, b) in outs[0].lines().zip(outs[2].lines()).skip(1).take(3) {
        let (fa, fb): (Vec<&str>, Vec<&str>) = (a.split(',').collect(), b.split(',').collect());
        assert_eq!((fa[1], fa[11], fa[12]), (fb[1], fb[11], fb[12]));
        for k in 2..11 {
            let (x, y): (f32, f32) = (fa[k].parse().unwrap(), fb[k].parse().unwrap());
            assert!(
                (x - y).abs() <= 1e-5 * x.abs().max(1.0),
                "field {k}: {a} vs {b}"
            );
        }
    }
}

#[test]
fn render_through_embree() {
    let d = temp_dir("embree-render");
    let scene =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/derived/killeroo-simple-mesh.pbrt");
    let o = succeeds(
        bin()
            .arg("render")
            .arg(&scene)
            .args([
                "--method",
                "embree",
                "--res",
                "32x32",
                "--spp",
                "1",
                "--no-table",
                "-o",
            ])
            .arg(d.join("k.png")),
    );
    assert!(stdout(&o).contains("method embree"));
}

#[test]
fn diff_tables_disagreements_and_writes_the_rays_that_reproduce_them() {
    let d = temp_dir("diff");
    let scene =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/houdini/test_cone_caps.pbrt");
    let out = d.join("bad.csv");
    let o = succeeds(
        bin()
            .arg("diff")
            .arg(&scene)
            .args(["--res", "24x18", "-o"])
            .arg(&out),
    );
    let text = stdout(&o);
    for needle in [
        "432 rays",
        "hit/miss",
        "watertight",
        "embree-robust",
        "the exact answer sides with",
    ] {
        assert!(text.contains(needle), "'{needle}' missing: {text}");
    }
    // the cone cannot go to Embree: listed, and its rays disagree by primitive
    assert!(
        stderr(&o).contains("embree: cannot represent shape 2 (cone)"),
        "{}",
        stderr(&o)
    );
    let rays = std::fs::read_to_string(&out).unwrap();
    assert!(rays.lines().nth(1) == Some("ox,oy,oz,dx,dy,dz,tmax"));
    // the written rays are a valid input of trace, and diff again
    succeeds(bin().arg("diff").arg(&scene).arg("--rays").arg(&out));
}

#[test]
fn embree_takes_ellipsoids_and_ellipses_as_instances() {
    let d = temp_dir("instances");
    let scene = write(&d, "s.pbrt", "WorldBegin\nAttributeBegin\nScale 2 1 0.5\nShape \"sphere\"\nAttributeEnd\nAttributeBegin\nTranslate 5 0 0\nScale 1 3 1\nShape \"disk\"\nAttributeEnd\n");
    let rays = write(
        &d,
        "r.csv",
        "ox,oy,oz,dx,dy,dz\n0,0,-5,0,0,1\n1.5,0,-5,0,0,1\n5,2.5,5,0,0,-1\n5,3.5,5,0,0,-1\n",
    );
    let run = |m: &str| {
        let o = bin()
            .arg("trace")
            .arg(&scene)
            .arg("--rays")
            .arg(&rays)
            .args(["--method", m])
            .output()
            .unwrap();
        assert!(o.status.success(), "{m}: {}", stderr(&o));
        assert!(!stderr(&o).contains("cannot represent"), "{}", stderr(&o));
        stdout(&o)
    };
    let (e, r) = (run("embree"), run("reference"));
    for (a, b) in e.lines().zip(r.lines()).skip(1) {
        let (fa, fb): (Vec<&str>, Vec<&str>) = (a.split(',').collect(), b.split(',').collect());
        assert_eq!((fa[1], fa.get(11)), (fb[1], fb.get(11)), "{a} vs {b}");
        if fa[1] == "1" {
            let (x, y): (f32, f32) = (fa[2].parse().unwrap(), fb[2].parse().unwrap());
            assert!((x - y).abs() <= 1e-5 * y, "{a} vs {b}");
        }
    }
    assert_eq!(e.lines().nth(4), Some("3,0,,,,,,,,,,,"));
}

#[test]
fn plymesh_reads_uvs() {
    let d = temp_dir("plyuv");
    let ascii = "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nproperty float u\nproperty float v\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0 0 0\n1 0 0 1 0\n0 1 0 0 1\n3 0 1 2\n";
    std::fs::write(d.join("t.ply"), ascii).unwrap();
    let scene = write(
        &d,
        "s.pbrt",
        "WorldBegin\nShape \"plymesh\" \"string filename\" \"t.ply\"\n",
    );
    let rays = write(&d, "r.csv", "ox,oy,oz,dx,dy,dz\n0.25,0.5,1,0,0,-1\n");
    let o = succeeds(bin().arg("trace").arg(&scene).arg("--rays").arg(&rays));
    // (u, v) interpolated from the file's uvs: at (0.25, 0.5) they are (0.25, 0.5)
    let out = stdout(&o);
    let f: Vec<&str> = out.lines().nth(1).unwrap().split(',').collect();
    assert_eq!((f[9], f[10]), ("0.25", "0.5"), "{out}");
}

/// A height field traces through every triangle method, the walk over
/// cells, the reference and Embree (its grid), all agreeing on easy rays;
/// `diff` and `render` take it too.
#[test]
fn heightfields_trace_by_every_method_reference_and_embree() {
    let d = temp_dir("heightfield");
    let terrain = "WorldBegin\nTranslate -0.5 -0.5 0\nShape \"heightfield\" \"integer nu\" 3 \"integer nv\" 3 \"float Pz\" [0 0.1 0  0.1 0.4 0.1  0 0.1 0]";
    let mesh = write(&d, "mesh.pbrt", terrain);
    let cells = write(
        &d,
        "cells.pbrt",
        &terrain.replace(
            "\"float Pz\"",
            "\"string intersector\" \"cells\" \"float Pz\"",
        ),
    );
    // straight down onto cell (1, 1)'s lower triangle (file index 6) at
    // object (0.6, 0.55): there z = 0.4 − 0.3·0.2 − 0.1·0.1 = 0.33, so t = 4.67;
    // onto cell (0, 0)'s upper triangle (index 1) at (0.1, 0.3): z = 0.12,
    // t = 4.88; and a miss beside the grid
    let rays = write(
        &d,
        "r.csv",
        "ox,oy,oz,dx,dy,dz,tmax\n0.1,0.05,5,0,0,-1,inf\n-0.4,-0.2,5,0,0,-1,inf\n2,2,5,0,0,-1,inf\n",
    );
    let trace = |scene: &Path, method: &str| {
        let o = bin()
            .arg("trace")
            .arg(scene)
            .arg("--rays")
            .arg(&rays)
            .args(["--method", method])
            .output()
            .unwrap();
        assert!(o.status.success(), "{method}: {}", stderr(&o));
        stdout(&o)
            .lines()
            .skip(1)
            .map(|l| {
                let f: Vec<&str> = l.split(',').collect();
                (f[1] == "1", f[2].parse::<f32>().ok(), f[12].to_string())
            })
            .collect::<Vec<_>>()
    };
    let check = |got: Vec<(bool, Option<f32>, String)>, what: &str| {
        for (k, (t, prim)) in [(4.67f32, "6"), (4.88, "1")].into_iter().enumerate() {
            assert!(got[k].0, "{what}: ray {k} missed");
            assert!((got[k].1.unwrap() - t).abs() < 1e-5, "{what}: {got:?}");
            assert_eq!(got[k].2, prim, "{what}: {got:?}");
        }
        assert!(!got[2].0, "{what}: {got:?}");
    };
    for m in [
        "algebraic",
        "cramer",
        "moller-trumbore",
        "watertight",
        "reference",
        "embree",
        "embree-robust",
    ] {
        check(trace(&mesh, m), m);
    }
    let exact = traced(&mesh, &rays, "reference");
    for m in ["embree", "embree-robust"] {
        assert_embree_matches_exact(&traced(&mesh, &rays, m), &exact, m);
    }
    check(trace(&cells, "watertight"), "cells");
    succeeds(bin().arg("diff").arg(&mesh).args(["--res", "8x6"]));
}

/// A refinement that fails (heights that overflow once scaled) is an error
/// at the shape's directive and exit status 1, not a silent miss.
#[test]
fn a_failing_refinement_is_an_error_of_the_run() {
    let d = temp_dir("refine");
    let scene = write(
        &d,
        "s.pbrt",
        "WorldBegin\nScale 1 1 1e10\nShape \"heightfield\" \"integer nu\" 2 \"integer nv\" 2 \"float Pz\" [0 0 0 3e30]\n",
    );
    let rays = write(
        &d,
        "r.csv",
        "ox,oy,oz,dx,dy,dz,tmax\n0.5,0.5,-1,0,0,1,inf\n",
    );
    fails_with(
        bin().arg("trace").arg(&scene).arg("--rays").arg(&rays),
        "s.pbrt:3:1: Shape \"heightfield\": refining heightfield failed",
    );
}

/// A NURBS patch traces through every triangle method, the true-surface
/// intersector, the reference and Embree, all agreeing on an easy ray.
#[test]
fn nurbs_trace_by_every_method_reference_and_embree() {
    let d = temp_dir("nurbs");
    // a bilinear patch: the plane z = 0 over [0, 1]², so every path agrees
    // exactly: t = 5 at (0.3, 0.6)
    let patch = "WorldBegin\nShape \"nurbs\" \"integer nu\" 2 \"integer nv\" 2 \"integer uorder\" 2 \"integer vorder\" 2 \"float uknots\" [0 0 1 1] \"float vknots\" [0 0 1 1] \"point3 P\" [0 0 0 1 0 0 0 1 0 1 1 0]";
    let mesh = write(&d, "mesh.pbrt", patch);
    let surface = write(
        &d,
        "surface.pbrt",
        &format!("{patch} \"string intersector\" \"surface\""),
    );
    let rays = write(
        &d,
        "r.csv",
        "ox,oy,oz,dx,dy,dz,tmax\n0.3,0.6,5,0,0,-1,inf\n2,2,5,0,0,-1,inf\n",
    );
    assert_embree_matches_exact(
        &traced(&mesh, &rays, "embree"),
        &traced(&mesh, &rays, "reference"),
        "embree",
    );
    for (scene, m) in [
        (&mesh, "algebraic"),
        (&mesh, "cramer"),
        (&mesh, "moller-trumbore"),
        (&mesh, "watertight"),
        (&mesh, "reference"),
        (&mesh, "embree"),
        (&surface, "watertight"),
    ] {
        let o = bin()
            .arg("trace")
            .arg(scene)
            .arg("--rays")
            .arg(&rays)
            .args(["--method", m])
            .output()
            .unwrap();
        assert!(o.status.success(), "{m}: {}", stderr(&o));
        let out = stdout(&o);
        let lines: Vec<&str> = out.lines().collect();
        let f: Vec<f32> = lines[1].split(',').map(|x| x.parse().unwrap()).collect();
        let want = [0.0, 1.0, 5.0, 0.3, 0.6, 0.0, 0.0, 0.0, 1.0, 0.3, 0.6, 1.0];
        // Embree's t is judged by the exact one, within EMBREE_T_ULPS; the
        // point it gives is then up to that many ulps of 5 off along the ray
        let tol = if m == "embree" {
            1e-6 + EMBREE_T_ULPS as f32 * (5.0f32.next_up() - 5.0)
        } else {
            1e-6
        };
        for (k, (g, w)) in f.iter().zip(want).enumerate() {
            assert!((g - w).abs() <= tol, "{m}: field {k}: {out}");
        }
        assert_eq!(lines[2], "1,0,,,,,,,,,,,", "{m}");
    }
}

/// `diff` and `trace --method reference` take the houdini NURBS cube.
#[test]
fn diff_takes_nurbs() {
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/houdini/test_nurbs.pbrt");
    let o = succeeds(bin().arg("diff").arg(&scene).args(["--res", "16x12"]));
    assert!(stdout(&o).contains("192 rays"), "{}", stdout(&o));
    assert!(!stderr(&o).contains("cannot represent"), "{}", stderr(&o));
}

/// Subdivision surfaces through the CLI: every triangle method, the
/// reference and Embree agree on rays through the middle of a face (the
/// houdini Loop cube, the butterfly and Catmull–Clark scene of this
/// project), and `diff` takes them.
#[test]
fn subdivision_surfaces_trace_by_every_method_reference_and_embree() {
    let d = temp_dir("subdiv");
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data");
    let rays = write(
        &d,
        "r.csv",
        "ox,oy,oz,dx,dy,dz,tmax\n0.013,0.021,5,0,0,-1,inf\n-1.597,0.011,5,0,0,-1,inf\n2.403,0.017,5,0,0,-1,inf\n",
    );
    for scene in [
        "houdini/test_loopsubdiv.pbrt",
        "derived/butterfly-icosahedron.pbrt",
        "derived/catmull-clark-shapes.pbrt",
    ] {
        let mut answers = Vec::new();
        for m in [
            "algebraic",
            "cramer",
            "moller-trumbore",
            "watertight",
            "reference",
            "embree",
        ] {
            let o = bin()
                .arg("trace")
                .arg(root.join(scene))
                .arg("--rays")
                .arg(&rays)
                .args(["--method", m])
                .output()
                .unwrap();
            assert!(o.status.success(), "{scene} {m}: {}", stderr(&o));
            // hit, shape and primitive of each ray
            let rows: Vec<String> = stdout(&o)
                .lines()
                .skip(1)
                .map(|l| {
                    let f: Vec<&str> = l.split(',').collect();
                    format!("{},{},{}", f[1], f[11], f[12])
                })
                .collect();
            answers.push((m, rows));
        }
        assert!(
            answers[3].1.iter().any(|r| r.starts_with('1')),
            "{scene}: no hit"
        );
        for (m, rows) in &answers {
            assert_eq!(rows, &answers[4].1, "{scene}: {m} against the reference");
        }
        let o = bin()
            .arg("diff")
            .arg(root.join(scene))
            .args(["--res", "12x9"])
            .output()
            .unwrap();
        assert!(o.status.success(), "{scene}: {}", stderr(&o));
    }
}

/// A `Transform` or `ConcatTransform` whose bottom row is not 0 0 0 1 is an
/// error at its directive (a projective matrix made every path answer a
/// different question).
#[test]
fn projective_transforms_are_errors_at_the_directive() {
    let d = temp_dir("projective");
    for directive in ["Transform", "ConcatTransform"] {
        let scene = write(
            &d,
            &format!("{directive}.pbrt"),
            &format!("WorldBegin\n{directive} [1 0 0 0  0 1 0 0  0 0 1 0.5  0 0 0 1]\nShape \"sphere\"\n"),
        );
        let rays = write(&d, "r.csv", "ox,oy,oz,dx,dy,dz\n0,0,-5,0,0,1\n");
        fails_with(
            bin().arg("trace").arg(&scene).arg("--rays").arg(&rays),
            &format!("{directive}.pbrt:2:1: {directive}: the matrix is not affine (its bottom row is 0 0 0.5 1, not 0 0 0 1)"),
        );
    }
}

/// The geometric normal is unit length under huge and tiny scales: a disk
/// under `Scale 1e22` (|n| was 1.0097) and `Scale 1e-22`, and a sphere under
/// `Scale 1e22`.
#[test]
fn normals_are_unit_under_extreme_scales() {
    let d = temp_dir("unit-normals");
    let cases = [
        (
            "Scale 1e22 1e22 1e22\nShape \"disk\"",
            "0.1e22,0.2e22,5e22,0,0,-1",
        ),
        (
            "Scale 1e-22 1e-22 1e-22\nShape \"disk\"",
            "0.1e-22,0.2e-22,5e-22,0,0,-1",
        ),
        (
            "Scale 1e22 1e22 1e22\nShape \"sphere\"",
            "0.1e22,0.2e22,5e22,0,0,-1",
        ),
    ];
    for (k, (shape, ray)) in cases.iter().enumerate() {
        let scene = write(&d, &format!("s{k}.pbrt"), &format!("WorldBegin\n{shape}\n"));
        let rays = write(
            &d,
            &format!("r{k}.csv"),
            &format!("ox,oy,oz,dx,dy,dz\n{ray}\n"),
        );
        let o = bin()
            .arg("trace")
            .arg(&scene)
            .arg("--rays")
            .arg(&rays)
            .output()
            .unwrap();
        assert!(o.status.success(), "{shape}: {}", stderr(&o));
        let out = stdout(&o);
        let f: Vec<&str> = out.lines().nth(1).unwrap().split(',').collect();
        assert_eq!(f[1], "1", "{shape}: {out}");
        let n: Vec<f64> = f[6..9].iter().map(|x| x.parse().unwrap()).collect();
        let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
        assert!((len - 1.0).abs() < 1e-6, "{shape}: |n| = {len} ({out})");
    }
}

/// A float parameter past f32's range is an error at the parameter (it was
/// read as inf); `diff --ulps nan` is a usage error; an unknown report family
/// lists every family; and "alpha" 0 hides a mesh from the reference too.
#[test]
fn more_bad_input_and_alpha_in_every_path() {
    let d = temp_dir("more-bad");
    let rays = write(&d, "r.csv", "ox,oy,oz,dx,dy,dz\n0.2,0.2,-5,0,0,1\n");
    let uv = write(
        &d,
        "uv.pbrt",
        "WorldBegin\nShape \"trianglemesh\" \"point P\" [0 0 0 1 0 0 0 1 0] \"float uv\" [ 0 0 1 0 1e39 1 ]\n",
    );
    fails_with(
        bin().arg("trace").arg(&uv).arg("--rays").arg(&rays),
        "uv.pbrt:2:52: the number 1e39 of \"float uv\" is out of the range of f32",
    );
    let o = bin()
        .arg("diff")
        .arg(&uv)
        .args(["--ulps", "nan"])
        .output()
        .unwrap();
    assert!(
        !o.status.success() && stderr(&o).contains("'nan' is not a finite number of ulps"),
        "{}",
        stderr(&o)
    );
    let o = bin()
        .arg("report")
        .args(["--families", "nope"])
        .output()
        .unwrap();
    assert!(
        !o.status.success() && stderr(&o).contains("subdiv"),
        "{}",
        stderr(&o)
    );
    let hidden = write(
        &d,
        "alpha.pbrt",
        "WorldBegin\nShape \"trianglemesh\" \"point P\" [0 0 0 1 0 0 0 1 0] \"float alpha\" [ 0 ]\n",
    );
    for m in ["watertight", "reference", "embree", "embree-robust"] {
        let o = bin()
            .arg("trace")
            .arg(&hidden)
            .arg("--rays")
            .arg(&rays)
            .args(["--method", m])
            .output()
            .unwrap();
        assert!(o.status.success(), "{m}: {}", stderr(&o));
        assert_eq!(stdout(&o).lines().nth(1), Some("0,0,,,,,,,,,,,"), "{m}");
    }
}

/// A transform past f32's range is an error at the directive that made it
/// (it was reported as "singular" at the next Shape).
#[test]
fn a_transform_past_f32_is_an_error_where_it_is_made() {
    let d = temp_dir("big-transform");
    let rays = write(&d, "r.csv", "ox,oy,oz,dx,dy,dz\n0,0,-5,0,0,1\n");
    for (k, t) in ["Translate 1e39 0 0", "Scale 1e20 1 1\nScale 1e20 1 1"]
        .iter()
        .enumerate()
    {
        let scene = write(
            &d,
            &format!("s{k}.pbrt"),
            &format!("WorldBegin\n{t}\nShape \"sphere\"\n"),
        );
        let line = 1 + t.lines().count();
        let name = t.lines().last().unwrap().split(' ').next().unwrap();
        fails_with(
            bin().arg("trace").arg(&scene).arg("--rays").arg(&rays),
            &format!("s{k}.pbrt:{line}:1: {name}: the current transform leaves the range of f32"),
        );
    }
}

/// A ray beyond Embree's range (|component| > 1.844e18, its `FLT_LARGE`)
/// aborted the process inside Embree (exit 134). It is refused before it
/// reaches Embree, named by its line, its row left with an empty hit field,
/// and the rest of the run goes on; in the object space of an ellipsoid
/// (an Embree instance) the same; `diff` counts it as refused.
#[test]
fn rays_beyond_embrees_range_are_refused_by_line_and_the_run_goes_on() {
    let d = temp_dir("embree-range");
    let rays = write(
        &d,
        "r.csv",
        "ox,oy,oz,dx,dy,dz\n1.85e18,0,0,-1,0,0\n# a comment\n0,0,-5,0,0,1\n0,0,-5,0,0,2e18\n",
    );
    for m in ["embree", "embree-robust"] {
        let o = bin()
            .arg("trace")
            .arg("scenes/default.pbrt")
            .arg("--rays")
            .arg(&rays)
            .args(["--method", m])
            .output()
            .unwrap();
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(1), "{m}: {err}");
        assert!(
            err.contains("r.csv:2: ray 0:") && err.contains("origin"),
            "{err}"
        );
        assert!(
            err.contains("r.csv:5: ray 2:") && err.contains("direction"),
            "{err}"
        );
        assert!(err.contains("Embree refused 2 of 3 rays"), "{err}");
        let out = stdout(&o);
        let lines: Vec<&str> = out.lines().collect();
        assert_eq!(lines.len(), 4, "{out}");
        assert_eq!(lines[1], "0,,,,,,,,,,,,");
        assert!(lines[2].starts_with("1,1,5,"), "{out}");
        assert_eq!(lines[3], "2,,,,,,,,,,,,");
    }
    // an ellipsoid 1e-20 across goes to Embree as an instance: the ray in
    // its object space is 2.5e20 from the origin
    let scene = write(
        &d,
        "ellipsoid.pbrt",
        "WorldBegin\nScale 1e-20 1e-20 2e-20\nShape \"sphere\"\n",
    );
    let o = bin()
        .arg("trace")
        .arg(&scene)
        .arg("--rays")
        .arg(&rays)
        .args(["--method", "embree"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("r.csv:4: ray 1: Embree: in the object space of shape 1"),
        "{}",
        stderr(&o)
    );
    // diff goes on: Embree's two refusals counted, every other method answered
    let o = succeeds(
        bin()
            .arg("diff")
            .arg("scenes/default.pbrt")
            .arg("--rays")
            .arg(&rays),
    );
    let out = stdout(&o);
    let row = |name: &str| -> Vec<String> {
        out.lines()
            .find(|l| l.split_whitespace().next() == Some(name))
            .unwrap_or_else(|| panic!("no row {name}: {out}"))
            .split_whitespace()
            .map(String::from)
            .collect()
    };
    assert_eq!(row("embree").last().map(String::as_str), Some("2"), "{out}");
    assert_eq!(row("qform").last().map(String::as_str), Some("0"), "{out}");
}

/// A shape whose coordinates Embree cannot build (it would drop them
/// without a word) is listed as not representable, and `render --method
/// embree` with a camera beyond Embree's range writes its image, says how
/// many rays were refused and exits 1 instead of aborting.
#[test]
fn shapes_and_cameras_beyond_embrees_range_are_named() {
    let d = temp_dir("embree-range-scene");
    let scene = write(
        &d,
        "s.pbrt",
        "WorldBegin\nShape \"sphere\"\nShape \"trianglemesh\" \"point P\" [0 0 0 3e18 0 0 0 1 0] \"integer indices\" [0 1 2]\n",
    );
    let rays = write(&d, "r.csv", "ox,oy,oz,dx,dy,dz\n0,0,-5,0,0,1\n");
    let o = succeeds(
        bin()
            .arg("trace")
            .arg(&scene)
            .arg("--rays")
            .arg(&rays)
            .args(["--method", "embree"]),
    );
    assert!(
        stderr(&o).contains(
            "cannot represent shape 2 (trianglemesh): its world box has the coordinate 3e18"
        ),
        "{}",
        stderr(&o)
    );
    let far = write(
        &d,
        "far.pbrt",
        "LookAt 0 0 -3e18  0 0 0  0 1 0\nCamera \"perspective\"\nWorldBegin\nShape \"sphere\"\n",
    );
    let png = d.join("far.png");
    let o = bin()
        .arg("render")
        .arg(&far)
        .args(["--method", "embree", "--res", "8x8", "--spp", "1", "-o"])
        .arg(&png)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("Embree refused 64 rays"),
        "{}",
        stderr(&o)
    );
    assert!(png.exists());
}

/// The watertight test missed tiny triangles (its bound on `t` rejected
/// every hit on an octahedron 10⁻⁵ across seen from 5 away) and triangles
/// near 10²⁰ (its edge functions overflowed `f32`): it now hits every one,
/// as the reference does (and Möller–Trumbore and Embree the tiny ones).
#[test]
fn watertight_hits_tiny_and_huge_triangles() {
    let d = temp_dir("scales");
    let r = 1e-5f32;
    let p: Vec<String> = [
        [r, 0.0, 0.0],
        [-r, 0.0, 0.0],
        [0.0, r, 0.0],
        [0.0, -r, 0.0],
        [0.0, 0.0, r],
        [0.0, 0.0, -r],
    ]
    .iter()
    .flatten()
    .map(|x| x.to_string())
    .collect();
    let mut idx = Vec::new();
    for x in [0, 1] {
        for y in [2, 3] {
            for z in [4, 5] {
                idx.extend([x, y, z].map(|i: i32| i.to_string()));
            }
        }
    }
    let octa = write(
        &d,
        "octa.pbrt",
        &format!(
            "WorldBegin\nShape \"trianglemesh\" \"point P\" [{}] \"integer indices\" [{}]\n",
            p.join(" "),
            idx.join(" ")
        ),
    );
    let mut rays = String::from("ox,oy,oz,dx,dy,dz\n");
    for k in 0..1000 {
        // a 32 × 32 grid over the middle of the octahedron's shadow
        let (i, j) = ((k % 32) as f32, (k / 32) as f32);
        let x = (i / 31.0 - 0.5) * 0.8 * r;
        let y = (j / 31.0 - 0.5) * 0.8 * r;
        rays.push_str(&format!("{x},{y},-5,0,0,1\n"));
    }
    let rays = write(&d, "octa.csv", &rays);
    let huge = write(
        &d,
        "huge.pbrt",
        "WorldBegin\nShape \"trianglemesh\" \"point P\" [-1e20 -1e20 1e20  1e20 -1e20 1e20  0 1e20 1.5e20] \"integer indices\" [0 1 2]\n",
    );
    let huge_rays = write(
        &d,
        "huge.csv",
        "ox,oy,oz,dx,dy,dz\n0,0,0,0,0,1\n1e19,-3e19,-1e20,0,0,1\n",
    );
    // Möller–Trumbore's products overflow near 10²⁰, and Embree takes no
    // coordinate past 1.8·10¹⁸: the huge triangle is for the other two
    let all = ["watertight", "moller-trumbore", "embree", "reference"];
    let cases = [
        (&octa, &rays, 1000, &all[..]),
        (&huge, &huge_rays, 2, &["watertight", "reference"][..]),
    ];
    for (scene, rays, n, methods) in cases {
        for &m in methods {
            let o = bin()
                .arg("trace")
                .arg(scene)
                .arg("--rays")
                .arg(rays)
                .args(["--method", m])
                .output()
                .unwrap();
            assert!(o.status.success(), "{m}: {}", stderr(&o));
            let hits = stdout(&o)
                .lines()
                .skip(1)
                .filter(|l| l.split(',').nth(1) == Some("1"))
                .count();
            assert_eq!(hits, n, "{m} on {}", scene.display());
        }
    }
}

/// q-form took an underflowed `a = d·d` for an exact 0: a direction of
/// 10⁻²³ against the unit sphere gave t = 2.4·10²³ and p = (0, 0, −2.6),
/// and a unit sphere under `Scale 1e23` was missed. Every method now gives
/// the same point for `d` and `2⁻⁷⁶·d`, with `t` exactly 2⁷⁶ times larger,
/// and hits the scaled sphere where the reference does.
#[test]
fn every_method_is_invariant_under_a_power_of_two_direction() {
    let d = temp_dir("dir-scale");
    let sphere = write(&d, "s.pbrt", "WorldBegin\nShape \"sphere\"\n");
    let tiny = 2f32.powi(-76);
    let rays = write(
        &d,
        "r.csv",
        &format!(
            "ox,oy,oz,dx,dy,dz\n0.25,0.5,-5,0,0,1\n0.25,0.5,-5,0,0,{tiny:e}\n0,0,-5,0,0,1e-23\n"
        ),
    );
    let big = write(
        &d,
        "big.pbrt",
        "WorldBegin\nScale 1e23 1e23 1e23\nShape \"sphere\"\n",
    );
    let big_rays = write(&d, "big.csv", "ox,oy,oz,dx,dy,dz\n0.5,0.3,-5,0.1,0.2,1\n");
    let methods = [
        "textbook",
        "qform",
        "geometric",
        "hearn-baker",
        "hearn-baker-qform",
        "f64-qform",
        "interval",
        "reference",
    ];
    let fields = |o: &Output, row: usize| -> Vec<String> {
        stdout(o)
            .lines()
            .nth(row + 1)
            .unwrap()
            .split(',')
            .map(String::from)
            .collect()
    };
    let trace = |scene: &Path, rays: &Path, m: &str| {
        let o = bin()
            .arg("trace")
            .arg(scene)
            .arg("--rays")
            .arg(rays)
            .args(["--method", m])
            .output()
            .unwrap();
        assert!(o.status.success(), "{m}: {}", stderr(&o));
        o
    };
    for m in methods {
        let o = trace(&sphere, &rays, m);
        let (a, b) = (fields(&o, 0), fields(&o, 1));
        assert_eq!((a[1].as_str(), b[1].as_str()), ("1", "1"), "{m}");
        let (ta, tb): (f32, f32) = (a[2].parse().unwrap(), b[2].parse().unwrap());
        assert_eq!(tb, ta / tiny, "{m}: t");
        assert_eq!(a[3..], b[3..], "{m}: the point, normal and uv");
        // t = 4·10²³ within a few ulps, the point on the sphere
        let c = fields(&o, 2);
        let t: f32 = c[2].parse().unwrap();
        assert!((t / 4e23 - 1.0).abs() < 1e-6, "{m}: t = {t}");
        let z: f32 = c[5].parse().unwrap();
        assert!((z + 1.0).abs() < 1e-6, "{m}: z = {z}");
        let o = trace(&big, &big_rays, m);
        assert_eq!(fields(&o, 0)[1], "1", "{m}: the sphere under Scale 1e23");
    }
}

/// Every reader bounds what it reads: a `plymesh`, a scene, an `Include`
/// and a rays file that are `/dev/zero` (which allocated until the process
/// aborted) are positioned errors at once, as is a PLY header that promises
/// more elements than its file holds. Text that is not UTF-8 is an error at
/// its line and column; a byte-order mark is accepted and a NUL shown
/// escaped; lone CR line endings count lines.
#[test]
fn readers_are_bounded_and_positioned() {
    let d = temp_dir("readers");
    let rays = write(&d, "r.csv", "ox,oy,oz,dx,dy,dz\n0,0,-5,0,0,1\n");
    let ply_zero = write(
        &d,
        "plyzero.pbrt",
        "WorldBegin\nShape \"plymesh\" \"string filename\" \"/dev/zero\"\n",
    );
    fails_with(
        bin().arg("trace").arg(&ply_zero).arg("--rays").arg(&rays),
        "plyzero.pbrt:2:17: plymesh '/dev/zero': not a PLY file: no end_header in its first 1 MiB",
    );
    let lying = "ply\nformat binary_little_endian 1.0\nelement vertex 4000000000\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n";
    std::fs::write(d.join("lying.ply"), lying).unwrap();
    let ply_lying = write(
        &d,
        "lying.pbrt",
        "WorldBegin\nShape \"plymesh\" \"string filename\" \"lying.ply\"\n",
    );
    fails_with(
        bin().arg("trace").arg(&ply_lying).arg("--rays").arg(&rays),
        "the header promises 4000000000 \"vertex\" elements",
    );
    fails_with(
        bin().arg("trace").arg("/dev/zero").arg("--rays").arg(&rays),
        "/dev/zero:1:1: the line is longer than 64 MiB",
    );
    let inc = write(&d, "inc.pbrt", "WorldBegin\nInclude \"/dev/zero\"\n");
    fails_with(
        bin().arg("trace").arg(&inc).arg("--rays").arg(&rays),
        "inc.pbrt:2:9: cannot read included file: /dev/zero:1: the line is longer",
    );
    fails_with(
        bin().arg("trace").arg(&inc).arg("--rays").arg("/dev/zero"),
        "/dev/zero:1:",
    );
    // not UTF-8: the line and column of the bad byte
    let p = d.join("latin1.pbrt");
    std::fs::write(&p, b"WorldBegin\nShape \"sph\xe8re\"\n").unwrap();
    fails_with(
        bin().arg("trace").arg(&p).arg("--rays").arg(&rays),
        "latin1.pbrt:2:11: not UTF-8 text (the byte 0xe8)",
    );
    let p = d.join("bad-rays.csv");
    std::fs::write(&p, b"ox,oy,oz,dx,dy,dz\n0,0,\xff5,0,0,1\n").unwrap();
    fails_with(
        bin()
            .arg("trace")
            .arg("scenes/default.pbrt")
            .arg("--rays")
            .arg(&p),
        "bad-rays.csv:2:5: not UTF-8 text",
    );
    // a byte-order mark is accepted; a NUL is shown escaped, where it is
    let p = d.join("bom.pbrt");
    std::fs::write(&p, "\u{feff}WorldBegin\nShape \"sphere\"\n").unwrap();
    let o = succeeds(bin().arg("trace").arg(&p).arg("--rays").arg(&rays));
    assert!(stdout(&o).lines().nth(1).unwrap().starts_with("0,1,4,"));
    let p = d.join("nul.pbrt");
    std::fs::write(&p, "WorldBegin\nShape \u{0} \"sphere\"\n").unwrap();
    fails_with(
        bin().arg("trace").arg(&p).arg("--rays").arg(&rays),
        "nul.pbrt:2:7: unexpected character '\\0'",
    );
    // lone CR line endings: the error is on line 3, not line 1
    let p = d.join("cr.pbrt");
    std::fs::write(
        &p,
        "WorldBegin\r# a comment\rShape \"sphere\" \"float radius\" [ oops ]\r",
    )
    .unwrap();
    fails_with(
        bin().arg("trace").arg(&p).arg("--rays").arg(&rays),
        "cr.pbrt:3:",
    );
    let p = d.join("cr.csv");
    std::fs::write(&p, "ox,oy,oz,dx,dy,dz\r0,0,-5,0,0,1\r0,0,-5,0,0\r").unwrap();
    fails_with(
        bin()
            .arg("trace")
            .arg("scenes/default.pbrt")
            .arg("--rays")
            .arg(&p),
        "line 3: expected 6 fields",
    );
}

/// What can be checked before a long run is: an image past `--max-pixels`
/// (a 65536×65536 Film grew past 4 GB before writing anything), a report
/// past `--max-rays`, a report folder that is a file; every `tmax` that is
/// not positive is one error. A method that does not apply to a shape says
/// what is used instead, for every shape that refines too.
#[test]
fn limits_are_checked_before_the_work() {
    let d = temp_dir("limits");
    let big = write(
        &d,
        "big.pbrt",
        "Film \"image\" \"integer xresolution\" 65536 \"integer yresolution\" 65536\nWorldBegin\nShape \"sphere\"\n",
    );
    fails_with(
        bin()
            .arg("render")
            .arg(&big)
            .arg("-o")
            .arg(d.join("big.png")),
        "the image is 65536x65536, 4294967296 pixels, past the limit of 33554432",
    );
    assert!(!d.join("big.png").exists());
    succeeds(
        bin()
            .arg("render")
            .arg(&big)
            .args(["--res", "8x8", "--spp", "1", "-o"])
            .arg(d.join("small.png")),
    );
    fails_with(
        bin()
            .arg("render")
            .args(["--res", "9000x9000", "--max-pixels", "1000"]),
        "pass --max-pixels 81000000",
    );
    fails_with(
        bin().arg("report").args(["--rays", "1000000"]),
        "--rays 1000000 is past the limit of 20000",
    );
    // past what memory could hold, whatever the limit (this was a panic
    // in the progress bar's thread and a process that never exited)
    let most = u64::MAX.to_string();
    fails_with(
        bin()
            .arg("report")
            .args(["--rays", &most, "--max-rays", &most, "--families", "random"]),
        "that could be held in memory",
    );
    // an image that cannot be written fails before the render, not after
    let t = std::time::Instant::now();
    fails_with(
        bin().args(["render", "--res", "8x8", "-o", "/nonexistent/x.png"]),
        "cannot write '/nonexistent/x.png': there is no folder '/nonexistent'",
    );
    fails_with(
        bin().args(["render", "--res", "8x8", "-o"]).arg(&d),
        "it is a folder",
    );
    assert!(t.elapsed().as_secs() < 5, "checked before the render");
    // a refinement's memory, estimated from its parameters, is checked
    // before it refines (fractalterrain levels 12 took 30 s and 4.6 GB from
    // one line), and the option lifts it
    let rays = write(&d, "limits.csv", "ox,oy,oz,dx,dy,dz\n0,0,5,0,0,-1\n");
    let terrain = write(
        &d,
        "terrain.pbrt",
        "WorldBegin\nShape \"fractalterrain\" \"integer levels\" 12\n",
    );
    let t = std::time::Instant::now();
    fails_with(
        bin().arg("trace").arg(&terrain).arg("--rays").arg(&rays),
        "terrain.pbrt:2:24: Shape \"fractalterrain\": invalid fractalterrain: levels 12 makes 33554432 triangles, about 4.7 GB refined (140 bytes a triangle), past the budget of 2.0 GB; pass --max-refine-bytes 4697620480 to refine it anyway",
    );
    assert!(t.elapsed().as_secs() < 5, "checked before the work");
    let cube = write(
        &d,
        "cc.pbrt",
        "WorldBegin\nShape \"catmullclark\" \"integer nverts\" [4 4 4 4 4 4] \"integer indices\" [0 1 2 3 4 7 6 5 0 4 5 1 1 5 6 2 2 6 7 3 3 7 4 0] \"point P\" [0 0 0 1 0 0 1 1 0 0 1 0 0 0 1 1 0 1 1 1 1 0 1 1] \"integer levels\" 2\n",
    );
    succeeds(bin().arg("trace").arg(&cube).arg("--rays").arg(&rays));
    fails_with(
        bin()
            .args(["--max-refine-bytes", "1000", "trace"])
            .arg(&cube)
            .arg("--rays")
            .arg(&rays),
        "levels 2 makes 192 triangles, about 0.0 GB refined (210 bytes a triangle), past the budget of 0.0 GB; pass --max-refine-bytes 40320",
    );
    // a chord tolerance no f32 tessellation can meet is refused at once
    // (1e-30 searched for 12 s before it said so), and the search for one
    // has a budget of work the option lifts
    let nurbs = |tol: &str| {
        format!("WorldBegin\nShape \"nurbs\" \"integer nu\" 3 \"integer nv\" 3 \"integer uorder\" 3 \"integer vorder\" 3 \"float uknots\" [0 0 0 1 1 1] \"float vknots\" [0 0 0 1 1 1] \"point P\" [0 0 0 1 0 1 2 0 0 0 1 1 1 1 3 2 1 1 0 2 0 1 2 1 2 2 0] \"float chordtolerance\" {tol}\n")
    };
    let fine = write(&d, "fine.pbrt", &nurbs("1e-30"));
    let t = std::time::Instant::now();
    fails_with(
        bin().arg("trace").arg(&fine).arg("--rays").arg(&rays),
        "fine.pbrt:2:1: Shape \"nurbs\": invalid nurbs: chord tolerance 0.000000000000000000000000000001 is below the f32 rounding of the surface's coordinates",
    );
    assert!(t.elapsed().as_secs() < 5, "refused before the search");
    let coarse = write(&d, "coarse.pbrt", &nurbs("1e-3"));
    succeeds(bin().arg("trace").arg(&coarse).arg("--rays").arg(&rays));
    fails_with(
        bin()
            .args(["--max-refine-work", "1000", "trace"])
            .arg(&coarse)
            .arg("--rays")
            .arg(&rays),
        "chord tolerance 0.001 on an order 3×3 surface needs more than 1000 basis products to search for",
    );
    // an Include fan-out (26 files, each including the next twice: 2^26
    // inclusions, which grew past 2.5 GB) stops at the limit, positioned
    for i in 0..26 {
        let text = if i < 25 {
            format!("Include \"f{0}.pbrt\"\nInclude \"f{0}.pbrt\"\n", i + 1)
        } else {
            "Shape \"sphere\"\n".to_string()
        };
        write(&d, &format!("f{i}.pbrt"), &text);
    }
    let fan = write(&d, "fan.pbrt", "WorldBegin\nInclude \"f0.pbrt\"\n");
    let rays1 = write(&d, "one.csv", "ox,oy,oz,dx,dy,dz\n0,0,5,0,0,-1\n");
    fails_with(
        bin().arg("trace").arg(&fan).arg("--rays").arg(&rays1),
        "f19.pbrt:1:9: more than 10000 files included in all",
    );
    // diff's camera grid has the same limit as render's image (40000x40000
    // aborted allocating 9.2 GB)
    fails_with(
        bin().arg("diff").arg(&big).args(["--res", "40000x40000"]),
        "the image is 40000x40000, 1600000000 pixels, past the limit of 33554432",
    );
    let file = write(&d, "afile", "x");
    let t = std::time::Instant::now();
    fails_with(
        bin()
            .arg("report")
            .args(["--rays", "5"])
            .arg("--out")
            .arg(&file),
        "exists and is not a folder",
    );
    assert!(t.elapsed().as_secs() < 5, "checked before the run");
    // notes name what a method means for shapes it does not apply to
    let hf = write(
        &d,
        "hf.pbrt",
        "WorldBegin\nShape \"heightfield\" \"integer nu\" 2 \"integer nv\" 2 \"float Pz\" [0 0 0 0]\nShape \"sphere\"\n",
    );
    let rays = write(&d, "r.csv", "ox,oy,oz,dx,dy,dz\n0.5,0.5,5,0,0,-1\n");
    for (m, note) in [
        (
            "textbook",
            "method textbook applies to quadrics; the meshes use watertight",
        ),
        (
            "cramer",
            "method cramer applies to triangles; the quadrics use qform",
        ),
    ] {
        let o = succeeds(
            bin()
                .arg("trace")
                .arg(&hf)
                .arg("--rays")
                .arg(&rays)
                .args(["--method", m]),
        );
        assert!(stderr(&o).contains(note), "{m}: {}", stderr(&o));
    }
}

/// A sweep split with `--shard K/N` and joined with `ulpray merge` gives
/// exactly the unsharded result: the same trace rows byte for byte, the
/// same diff table, the same report (all but the columns that are times).
#[test]
fn sharded_sweeps_merge_into_the_unsharded_result() {
    let d = temp_dir("shards");
    let mut rays = String::from("ox,oy,oz,dx,dy,dz\n");
    for i in 0..50 {
        let x = (i as f32 * 0.37).sin() * 3.0;
        let y = (i as f32 * 0.71).cos() * 2.0;
        rays.push_str(&format!("{x},{y},-8,{},{},1\n", -x * 0.1, -y * 0.1));
    }
    let rays = write(&d, "r.csv", &rays);
    let run = |args: &[&str]| {
        let o = bin().args(args).output().unwrap();
        assert!(o.status.success(), "{args:?}: {}", stderr(&o));
        o
    };
    let rays_s = rays.to_str().unwrap();
    let full = stdout(&run(&["trace", "scenes/default.pbrt", "--rays", rays_s]));
    let mut parts = Vec::new();
    for k in [2, 0, 1] {
        let out = d.join(format!("t{k}.csv"));
        run(&[
            "trace",
            "scenes/default.pbrt",
            "--rays",
            rays_s,
            "--shard",
            &format!("{k}/3"),
            "-o",
            out.to_str().unwrap(),
        ]);
        parts.push(out);
    }
    let mut merge = vec!["merge", "trace"];
    merge.extend(parts.iter().map(|p| p.to_str().unwrap()));
    assert_eq!(stdout(&run(&merge)), full);
    // a shard missing is an error that names it
    fails_with(
        bin().args(["merge", "trace"]).arg(&parts[0]).arg(&parts[1]),
        "missing shards: 1/3",
    );
    // a shard of another rays file of as many rays is refused (it was merged)
    let text = std::fs::read_to_string(&rays).unwrap();
    let mut other: Vec<&str> = text.lines().collect();
    other[1] = "0.25,0,-8,0,0,1";
    let other = write(&d, "other.csv", &(other.join("\n") + "\n"));
    let other_out = d.join("other0.csv");
    run(&[
        "trace",
        "scenes/default.pbrt",
        "--rays",
        other.to_str().unwrap(),
        "--shard",
        "0/3",
        "-o",
        other_out.to_str().unwrap(),
    ]);
    fails_with(
        bin()
            .args(["merge", "trace"])
            .arg(&parts[0])
            .arg(&other_out)
            .arg(&parts[2]),
        "other0.csv: traced from another rays file",
    );
    // a row that is not one trace writes is an error at its line (`1,1,,,,`
    // was merged as it stood)
    let text = std::fs::read_to_string(&parts[1]).unwrap();
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    let first = lines[2].split(',').next().unwrap().to_string();
    lines[2] = format!("{first},1,,,,,,,,,,,");
    let bad = d.join("bad-shard.csv");
    std::fs::write(&bad, lines.join("\n") + "\n").unwrap();
    fails_with(
        bin()
            .args(["merge", "trace"])
            .arg(&parts[0])
            .arg(&bad)
            .arg(&parts[2]),
        "bad-shard.csv:3: not a row of trace's output: t '' of a hit is not a number",
    );
    // diff: the tallies add up to the unsharded table
    let table = |o: &Output| -> String {
        stdout(o)
            .lines()
            .filter(|l| !l.starts_with("time:"))
            .map(|l| format!("{l}\n"))
            .collect()
    };
    let full = table(&run(&["diff", "scenes/default.pbrt", "--rays", rays_s]));
    let mut merge = vec!["merge".to_string(), "diff".to_string()];
    for k in 0..2 {
        let t = d.join(format!("d{k}.csv"));
        run(&[
            "diff",
            "scenes/default.pbrt",
            "--rays",
            rays_s,
            "--shard",
            &format!("{k}/2"),
            "--tally",
            t.to_str().unwrap(),
        ]);
        merge.push(t.to_str().unwrap().to_string());
    }
    assert_eq!(
        stdout(&run(&merge.iter().map(String::as_str).collect::<Vec<_>>())),
        full
    );
    // a tally of another rays file is refused
    let t = d.join("other-d1.csv");
    run(&[
        "diff",
        "scenes/default.pbrt",
        "--rays",
        other.to_str().unwrap(),
        "--shard",
        "1/2",
        "--tally",
        t.to_str().unwrap(),
    ]);
    fails_with(
        bin().args(["merge", "diff", &merge[2]]).arg(&t),
        "other-d1.csv: judged from another rays file",
    );
    // report: the merged report is the unsharded one, times aside
    let whole = d.join("whole");
    run(&[
        "report",
        "--rays",
        "24",
        "--families",
        "random,sliver",
        "--out",
        whole.to_str().unwrap(),
    ]);
    let mut merge = vec!["merge".to_string(), "report".to_string()];
    for k in 0..3 {
        let s = d.join(format!("s{k}.txt"));
        run(&[
            "report",
            "--rays",
            "24",
            "--families",
            "random,sliver",
            "--shard",
            &format!("{k}/3"),
            "--samples",
            s.to_str().unwrap(),
        ]);
        merge.push(s.to_str().unwrap().to_string());
    }
    let joined = d.join("joined");
    merge.extend(["-o".to_string(), joined.to_str().unwrap().to_string()]);
    run(&merge.iter().map(String::as_str).collect::<Vec<_>>());
    let (a, b) = (
        untimed(&whole.join("report.md")),
        untimed(&joined.join("report.md")),
    );
    assert!(a.len() > 40);
    assert_eq!(a, b);
}

/// A report's markdown without its times: the last column of every table
/// row (ns/ray), the reference-cost table, which is all times, and the
/// method-choice summary, whose "cheapest" is chosen by time.
fn untimed(p: &Path) -> Vec<String> {
    let text = std::fs::read_to_string(p).unwrap();
    let mut in_choice = false;
    text.lines()
        .filter(|l| {
            if l.starts_with("## ") {
                in_choice = l.starts_with("## Which method to use");
            }
            !in_choice
        })
        .filter(|l| !l.starts_with("| 64 ") && !l.starts_with("| 128 ") && !l.starts_with("| 256 "))
        .map(
            |l| match (l.starts_with("| "), l.trim_end().strip_suffix(" |")) {
                (true, Some(body)) => body
                    .rsplit_once(" | ")
                    .map_or(l.to_string(), |(a, _)| a.to_string()),
                _ => l.to_string(),
            },
        )
        .collect()
}

/// Renders, `trace` output and the report's tables are bit-identical across
/// runs and across thread counts (`RAYON_NUM_THREADS` 1 and 2).
#[test]
fn outputs_are_identical_across_runs_and_thread_counts() {
    let d = temp_dir("determinism");
    let mut rays = String::from("ox,oy,oz,dx,dy,dz\n");
    for i in 0..200 {
        let x = (i as f32 * 0.13).sin() * 4.0;
        let y = (i as f32 * 0.29).cos() * 2.0;
        rays.push_str(&format!("{x},{y},-8,{},{},1\n", -x * 0.05, -y * 0.07));
    }
    let rays = write(&d, "r.csv", &rays);
    let mut outputs: Vec<(Vec<u8>, String, Vec<String>)> = Vec::new();
    for (run, threads) in [(0, "1"), (1, "2"), (2, "2")] {
        let png = d.join(format!("img{run}.png"));
        succeeds(
            bin()
                .env("RAYON_NUM_THREADS", threads)
                .arg("render")
                .args(["--res", "64x36", "--no-table", "-o"])
                .arg(&png),
        );
        let o = succeeds(
            bin()
                .env("RAYON_NUM_THREADS", threads)
                .arg("trace")
                .arg("tests/data/derived/catmull-clark-shapes.pbrt")
                .arg("--rays")
                .arg(&rays),
        );
        let trace = stdout(&o);
        let rep = d.join(format!("rep{run}"));
        succeeds(
            bin()
                .env("RAYON_NUM_THREADS", threads)
                .arg("report")
                .args([
                    "--rays",
                    "16",
                    "--families",
                    "random,grazing,tri_random",
                    "--out",
                ])
                .arg(&rep),
        );
        outputs.push((
            std::fs::read(&png).unwrap(),
            trace,
            untimed(&rep.join("report.md")),
        ));
    }
    for (k, o) in outputs.iter().enumerate().skip(1) {
        assert!(o.0 == outputs[0].0, "the render of run {k} differs");
        assert_eq!(o.1, outputs[0].1, "the trace of run {k} differs");
        assert_eq!(o.2, outputs[0].2, "the report of run {k} differs");
    }
}

const OBJECT: &str = r#"  Shape "sphere" "float radius" 0.5
  AttributeBegin
    Translate 1 0 0
    Scale 0.5 0.5 0.5
    Shape "trianglemesh" "point P" [-1 -1 0 1 -1 0 1 1 0 -1 1 0] "integer indices" [0 1 2 0 2 3]
  AttributeEnd
  Translate -1 0 0
  Shape "disk" "float radius" 0.4
"#;

const PLACES: [&str; 2] = [
    "Translate 0 0 2\n  Rotate 30 0 1 0",
    "Translate 0 3 1\n  Scale 2 2 2",
];

/// Object instancing: an `ObjectInstance` refines into its object's shapes,
/// and every method, the reference and Embree give the same `t`, point,
/// normal and (u, v) as for the same shapes written out; the instance is one
/// shape, its shapes' primitives numbered one after another.
#[test]
fn object_instances_trace_as_their_shapes_written_out() {
    let d = temp_dir("instances");
    let mut inst = format!("WorldBegin\nObjectBegin \"thing\"\n{OBJECT}ObjectEnd\n");
    let mut flat = String::from("WorldBegin\n");
    for p in PLACES {
        inst.push_str(&format!(
            "AttributeBegin\n  {p}\n  ObjectInstance \"thing\"\nAttributeEnd\n"
        ));
        flat.push_str(&format!("AttributeBegin\n  {p}\n{OBJECT}AttributeEnd\n"));
    }
    let inst = write(&d, "inst.pbrt", &inst);
    let flat = write(&d, "flat.pbrt", &flat);
    let mut rays = String::from("ox,oy,oz,dx,dy,dz\n");
    for i in 0..20 {
        for j in 0..20 {
            let (x, y) = (-2.3 + 0.23 * i as f32, -1.0 + 0.3 * j as f32);
            rays.push_str(&format!(
                "{x},{y},-5,{},{},1\n",
                0.001 * i as f32,
                -0.002 * j as f32
            ));
        }
    }
    let rays = write(&d, "r.csv", &rays);
    let trace = |scene: &Path, m: &str| {
        let o = bin()
            .arg("trace")
            .arg(scene)
            .arg("--rays")
            .arg(&rays)
            .args(["--method", m])
            .output()
            .unwrap();
        assert!(o.status.success(), "{m}: {}", stderr(&o));
        stdout(&o)
    };
    for m in ["qform", "watertight", "interval", "reference", "embree"] {
        let (a, b) = (trace(&inst, m), trace(&flat, m));
        let geometry = |t: &str| -> Vec<String> {
            t.lines()
                .map(|l| l.split(',').take(11).collect::<Vec<_>>().join(","))
                .collect()
        };
        assert_eq!(geometry(&a), geometry(&b), "{m}");
        let hits = a
            .lines()
            .skip(1)
            .filter(|l| l.split(',').nth(1) == Some("1"))
            .count();
        assert!(hits > 100, "{m}: {hits} hits");
        // the object's three shapes take ids 1-3; the instances are 4 and 5;
        // inside one: the sphere is primitive 0, the two triangles 1 and 2,
        // the disk 3
        let mut seen = std::collections::BTreeSet::new();
        for l in a
            .lines()
            .skip(1)
            .filter(|l| l.split(',').nth(1) == Some("1"))
        {
            let f: Vec<&str> = l.split(',').collect();
            seen.insert((f[11].to_string(), f[12].to_string()));
        }
        let want: std::collections::BTreeSet<(String, String)> = ["4", "5"]
            .iter()
            .flat_map(|s| (0..4).map(move |p| (s.to_string(), p.to_string())))
            .collect();
        assert_eq!(seen, want, "{m}");
    }
    // diff takes it, and nothing disagrees that does not in the flat scene
    succeeds(bin().arg("diff").arg(&inst).arg("--rays").arg(&rays));
}

/// A refinement that fails is an error of the run at the shape's
/// directive, whoever asked for it and under every backend: an area light's
/// shape is refined when the scene is made (its area is what it emits
/// from), so its failure is reported even when the rays miss, rather than
/// the light emitting nothing; the reference names the directive too, not
/// only the ray that reached the shape.
#[test]
fn a_refinement_that_fails_is_a_positioned_error_under_every_method() {
    let d = temp_dir("light-refinement");
    let far = write(&d, "far.csv", "ox,oy,oz,dx,dy,dz\n100,100,100,1,0,0\n");
    let near = write(&d, "near.csv", "ox,oy,oz,dx,dy,dz\n0.5,0.5,-5,0,0,1\n");
    let shape = "Scale 1 1 1e38\nShape \"heightfield\" \"integer nu\" 2 \"integer nv\" 2 \"float Pz\" [0 0 0 30]\n";
    let light = write(
        &d,
        "light.pbrt",
        &format!("WorldBegin\nAttributeBegin\nAreaLightSource \"diffuse\"\n{shape}AttributeEnd\n"),
    );
    let plain = write(&d, "plain.pbrt", &format!("WorldBegin\n{shape}"));
    let why =
        "refining heightfield failed: degenerate heightfield: a transformed position is not finite";
    for m in ["qform", "certified", "embree", "reference"] {
        fails_with(
            bin()
                .args(["trace"])
                .arg(&light)
                .arg("--rays")
                .arg(&far)
                .args(["--method", m]),
            &format!("light.pbrt:5:1: Shape \"heightfield\": {why}"),
        );
        // Embree is not given a shape whose box it cannot represent (a note)
        if m != "embree" {
            fails_with(
                bin()
                    .args(["trace"])
                    .arg(&plain)
                    .arg("--rays")
                    .arg(&near)
                    .args(["--method", m]),
                &format!("plain.pbrt:3:1: Shape \"heightfield\": {why}"),
            );
        }
    }
}

/// An instance no ray reaches is never refined; a refinement that fails is
/// an error at the ObjectInstance; objects that nest, an instance inside an
/// object and an unknown object are positioned errors.
#[test]
fn object_instance_errors_and_laziness() {
    let d = temp_dir("instance-errors");
    let rays = write(&d, "r.csv", "ox,oy,oz,dx,dy,dz\n0,0,-5,0,0,1\n");
    for (k, (text, needle)) in [
        ("WorldBegin\nObjectInstance \"nope\"\n", "t0.pbrt:2:1: ObjectInstance: no object \"nope\""),
        ("WorldBegin\nObjectBegin \"a\"\nObjectBegin \"b\"\n", "t1.pbrt:3:1: ObjectBegin \"b\" inside ObjectBegin \"a\""),
        ("WorldBegin\nObjectBegin \"a\"\nShape \"sphere\"\nObjectInstance \"a\"\n", "t2.pbrt:4:1: ObjectInstance \"a\" inside ObjectBegin \"a\""),
        ("WorldBegin\nObjectEnd\n", "t3.pbrt:2:1: ObjectEnd without ObjectBegin"),
        ("WorldBegin\nObjectBegin \"a\"\nShape \"sphere\" \"float radius\" -1\nObjectEnd\n", "t4.pbrt:3:1: Shape \"sphere\""),
        (
            "WorldBegin\nObjectBegin \"a\"\nScale 1e30 1 1\nShape \"sphere\"\nObjectEnd\nScale 1e30 1 1\nObjectInstance \"a\"\n",
            "t5.pbrt:7:1: ObjectInstance \"a\": refining objectinstance failed: object \"a\", its shape at line 4",
        ),
    ]
    .iter()
    .enumerate()
    {
        let scene = write(&d, &format!("t{k}.pbrt"), text);
        fails_with(bin().arg("trace").arg(&scene).arg("--rays").arg(&rays), needle);
    }
    let scene = ulpray::scene::parse_source(
        &format!("WorldBegin\nObjectBegin \"o\"\n{OBJECT}ObjectEnd\nObjectInstance \"o\"\nTranslate 100 0 0\nObjectInstance \"o\"\n"),
        "lazy.pbrt",
        Path::new("."),
    )
    .unwrap();
    let r = ulpray::Ray::new(ulpray::Vec3::new(0.0, 0.0, -5.0), ulpray::Vec3::Z);
    assert!(scene.intersect(&r, ulpray::Method::QForm).is_some());
    let refined: Vec<bool> = scene
        .lazy_primitives()
        .map(|(_, l)| l.is_refined())
        .collect();
    assert_eq!(
        refined,
        [true, false],
        "only the instance the ray reaches is refined"
    );
}

/// `--method embree-surface` gives Catmull–Clark surfaces to Embree as its
/// own subdivision surfaces (of the control mesh, tessellation rate 128),
/// not as this project's refined triangles: its answers are Embree's
/// surface's, unlike `--method embree`'s, within 2% in `t` of the exact
/// answer on the level-3 mesh, and their normals face the same way.
#[test]
fn embree_surface_traces_catmull_clark_as_embrees_own_surface() {
    let d = temp_dir("embree-surface");
    let mut rays = String::from("ox,oy,oz,dx,dy,dz\n");
    for i in 0..20 {
        for j in 0..10 {
            let (x, z) = (-3.3 + 0.35 * i as f32, -0.5 + 0.19 * j as f32);
            rays.push_str(&format!("{x},-7,{z},0,1,0\n"));
        }
    }
    let rays = write(&d, "r.csv", &rays);
    let scene =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/derived/catmull-clark-shapes.pbrt");
    let trace = |m: &str| -> Vec<Vec<String>> {
        let o = bin()
            .arg("trace")
            .arg(&scene)
            .arg("--rays")
            .arg(&rays)
            .args(["--method", m])
            .output()
            .unwrap();
        assert!(o.status.success(), "{m}: {}", stderr(&o));
        stdout(&o)
            .lines()
            .skip(1)
            .map(|l| l.split(',').map(String::from).collect())
            .collect()
    };
    let (surface, triangles, exact) =
        (trace("embree-surface"), trace("embree"), trace("reference"));
    let (mut both, mut differ_from_triangles) = (0, 0);
    for ((s, t), e) in surface.iter().zip(&triangles).zip(&exact) {
        let on_cc = |r: &Vec<String>| r[1] == "1" && r[11] != "1";
        if on_cc(s) && on_cc(e) {
            both += 1;
            let f = |r: &Vec<String>, k: usize| r[k].parse::<f32>().unwrap();
            assert!((f(s, 2) / f(e, 2) - 1.0).abs() < 0.02, "{s:?} vs {e:?}");
            let dot = f(s, 6) * f(e, 6) + f(s, 7) * f(e, 7) + f(s, 8) * f(e, 8);
            assert!(dot > 0.9, "{s:?} vs {e:?}");
            differ_from_triangles += usize::from(s[2] != t[2]);
        }
    }
    assert!(both > 50, "{both}");
    assert!(
        differ_from_triangles > both / 2,
        "{differ_from_triangles} of {both}"
    );
}

/// `trace --method certified` on a mesh prints what `--method reference`
/// prints for the hit, `t`, the point, the shape and the triangle: on a ray
/// through the edge two triangles share (the first in the file wins), a ray
/// through a vertex, an ordinary ray, a ray at exactly `tmax` and a miss.
#[test]
fn trace_certified_on_a_mesh_is_the_reference() {
    let d = temp_dir("certified-mesh");
    let scene = write(
        &d,
        "s.pbrt",
        "WorldBegin\nShape \"trianglemesh\" \"point P\" [0 0 0 1 0 0 1 1 0 0 1 0] \"integer indices\" [0 1 2 0 2 3]\nWorldEnd\n",
    );
    let rays = write(
        &d,
        "r.csv",
        "ox,oy,oz,dx,dy,dz,tmax\n0.25,0.25,-3,0,0,1,inf\n-1,-2,-3,2,3,3,inf\n0.3,0.6,-3,0.01,0.02,1,inf\n0.3,0.6,-3,0,0,1,3\n2,2,-3,0,0,1,inf\n",
    );
    let run = |m: &str| {
        let o = succeeds(
            bin()
                .arg("trace")
                .arg(&scene)
                .arg("--rays")
                .arg(&rays)
                .args(["--method", m]),
        );
        stdout(&o)
    };
    let (cert, exact) = (run("certified"), run("reference"));
    // ray, hit, t, px, py, pz (columns 0-5) and shape, prim (11-12)
    let pick = |s: &str| -> Vec<String> {
        s.lines()
            .skip(1)
            .map(|l| {
                let f: Vec<&str> = l.split(',').collect();
                format!("{} {} {}", f[..6].join(","), f[11], f[12])
            })
            .collect()
    };
    assert_eq!(pick(&cert), pick(&exact));
    let rows = pick(&cert);
    assert_eq!(rows.len(), 5);
    assert!(rows[0].starts_with("0,1,3,0.25,0.25,0 "), "{}", rows[0]);
    assert!(rows[0].ends_with(" 0"), "shared edge: the first triangle");
    assert!(rows[1].starts_with("1,1,1,1,1,0 "), "{}", rows[1]);
    assert!(rows[3].starts_with("3,1,3,"), "{}", rows[3]);
    assert!(rows[4].starts_with("4,0,"), "{}", rows[4]);
}

/// Fractals trace by every method, the reference and Embree. Straight down
/// onto a depth-2 sponge over [−1, 1]³ (cells 2/9 a side): the columns of
/// cells whose x and y base-3 digits are both 1 at some level are holes all
/// the way through, the others hit the top face, `t` = 5 − 1 = 4; along x
/// through the middle, the tunnel of the level-0 cross. Bad parameters are
/// errors at the directive.
#[test]
fn fractals_trace_by_every_method_reference_and_embree() {
    let d = temp_dir("fractal");
    let sponge = write(
        &d,
        "sponge.pbrt",
        "WorldBegin\nShape \"menger\" \"integer depth\" [ 2 ]\n",
    );
    // cells (4, 4): x, y digits (1, 1) at level 0: a hole; (0, 0) and (2, 0)
    // filled; (1, 1): digits (1, 1) at level 1: a hole; (1, 0) filled
    let rays = write(
        &d,
        "r.csv",
        "ox,oy,oz,dx,dy,dz,tmax\n0.1,0.1,5,0,0,-1,inf\n-0.9,-0.9,5,0,0,-1,inf\n-0.5,-0.9,5,0,0,-1,inf\n-0.6667,-0.6667,5,0,0,-1,inf\n-0.6667,-0.9,5,0,0,-1,inf\n-5,0.1,0.1,1,0,0,inf\n",
    );
    let expect = [None, Some(4.0f32), Some(4.0), None, Some(4.0), None];
    let exact = traced(&sponge, &rays, "reference");
    for m in [
        "algebraic",
        "cramer",
        "moller-trumbore",
        "watertight",
        "certified",
        "reference",
    ] {
        let got: Vec<Option<f32>> = traced(&sponge, &rays, m)
            .into_iter()
            .map(|h| h.map(|(t, _)| t as f32))
            .collect();
        assert_eq!(got, expect, "{m}");
    }
    for m in ["embree", "embree-robust"] {
        assert_embree_matches_exact(&traced(&sponge, &rays, m), &exact, m);
    }
    // a sponge and a terrain: every method, Embree and the reference on
    // the camera's rays; certified agrees with the reference on every ray
    let both = write(
        &d,
        "both.pbrt",
        "LookAt 3 -4 2.5  0 0 0  0 0 1\nCamera \"perspective\" \"float fov\" [ 35 ]\nWorldBegin\nShape \"menger\" \"integer depth\" [ 2 ]\nTranslate -3 -3 -1.2\nScale 6 6 1\nShape \"fractalterrain\" \"integer levels\" [ 4 ] \"integer seed\" [ 3 ]\n",
    );
    let o = succeeds(bin().arg("diff").arg(&both).args(["--res", "24x24"]));
    let text = stdout(&o);
    let certified = text
        .lines()
        .find(|l| l.starts_with("certified "))
        .unwrap_or_else(|| panic!("{text}"));
    let counts: Vec<&str> = certified.split_whitespace().skip(1).collect();
    assert_eq!(counts, ["0", "0", "0", "0"], "{certified}");
    assert!(
        text.contains("against embree: 0 rays differ in hit or primitive"),
        "{text}"
    );
    for (scene, needle) in [
        ("Shape \"menger\" \"integer depth\" [ 6 ]", "bad.pbrt:2:16: Shape \"menger\": invalid menger: depth 6 makes 258097152 triangles: at most depth 5"),
        ("Shape \"menger\" \"string depth\" \"auto\" \"integer maxdepth\" [ 9 ]", "bad.pbrt:2:38: Shape \"menger\": \"maxdepth\" is 9: 0 to 5"),
        ("Shape \"menger\" \"string depth\" \"deep\"", "bad.pbrt:2:16: Shape \"menger\": \"depth\" is \"deep\": an integer or \"auto\""),
        ("Shape \"fractalterrain\" \"float roughness\" [ -1 ]", "bad.pbrt:2:24: Shape \"fractalterrain\": invalid fractalterrain: roughness is -1"),
        ("Shape \"fractalterrain\" \"integer levels\" [ 13 ]", "bad.pbrt:2:24: Shape \"fractalterrain\": invalid fractalterrain: levels is 13: at most 12"),
    ] {
        let bad = write(&d, "bad.pbrt", &format!("WorldBegin\n{scene}\n"));
        fails_with(bin().arg("trace").arg(&bad).arg("--rays").arg(&rays), needle);
    }
}

/// Surfels trace by every method, the reference and Embree. Discs of radius
/// 0.5: at the origin facing +z, at z = 1 (normal (0, 0, 3), normalized),
/// at x = 2 facing +x. Straight down at x = 0.4 the upper disc, t = 4; at
/// x = 0.6 nothing; from z = 0.5 the lower one, t = 0.5; along −x at y = 0.3
/// the third, t = 3; at x = 0.5, exactly on the rim of the upper one, a hit
/// (the disc is closed), which Embree's discs leave out. Bad clouds are
/// errors at the directive.
#[test]
fn surfels_trace_by_every_method_reference_and_embree() {
    let d = temp_dir("surfels");
    let points = "Shape \"surfels\" \"point P\" [ 0 0 0  0 0 1  2 0 0 ] \"normal N\" [ 0 0 1  0 0 3  1 0 0 ] \"float radius\" [ 0.5 ]";
    let scene = write(&d, "s.pbrt", &format!("WorldBegin\n{points}\n"));
    let rays = write(
        &d,
        "r.csv",
        "ox,oy,oz,dx,dy,dz,tmax\n0.4,0,5,0,0,-1,inf\n0.6,0,5,0,0,-1,inf\n0.4,0,0.5,0,0,-1,inf\n5,0.3,0,-1,0,0,inf\n0.5,0,5,0,0,-1,inf\n",
    );
    let expect = [
        Some((4.0f32, 1)),
        None,
        Some((0.5, 0)),
        Some((3.0, 2)),
        Some((4.0, 1)),
    ];
    for m in ["qform", "textbook", "watertight", "certified", "reference"] {
        let got: Vec<Option<(f32, u32)>> = traced(&scene, &rays, m)
            .into_iter()
            .map(|h| h.map(|(t, p)| (t as f32, p)))
            .collect();
        assert_eq!(got, expect, "{m}");
    }
    let exact = traced(&scene, &rays, "reference");
    for m in ["embree", "embree-robust"] {
        let got = traced(&scene, &rays, m);
        assert_embree_matches_exact(&got[..4], &exact[..4], m);
        assert_eq!(got[4], None, "{m}: Embree's disc now takes its rim");
    }
    for (shape, needle) in [
        (points.replace("0 0 3", "0 0 0"), "point 1's normal is zero"),
        (
            points.replace("\"float radius\" [ 0.5 ]", ""),
            "needs \"float radius\"",
        ),
        (
            points.replace("\"float radius\" [ 0.5 ]", "\"float radius\" [ -1 ]"),
            "bad.pbrt:3:86: Shape \"surfels\": invalid surfels: the radius is -1: it must be positive",
        ),
        (points.replace("2 0 0 ]", "]"), "3 normals for 2 points"),
        (
            format!("Scale 1 2 1\n{points}"),
            "bad.pbrt:4:1: Shape \"surfels\": invalid surfels: the transform is not a similarity",
        ),
        (
            "Shape \"surfels\" \"string filename\" \"none.ply\" \"float radius\" 1".to_string(),
            "surfels '",
        ),
    ] {
        let bad = write(&d, "bad.pbrt", &format!("WorldBegin\n\n{shape}\n"));
        fails_with(
            bin().arg("trace").arg(&bad).arg("--rays").arg(&rays),
            needle,
        );
    }
}

/// CSG traces by every method and the reference. A unit ball and a cube of
/// side 1.6 about the origin. Straight down the axis: the intersection
/// enters at the cube's top (z = 0.8, inside the ball), t = 4.2; the union
/// at the ball's top, t = 4; the cube minus the ball is a hole there (the
/// column through the middle lies in the ball), a miss. Down at x = y = 0.7:
/// the cube's top corner is outside the ball, so the intersection enters the
/// ball at z = √0.02, t = 5 − √0.02; the union and the difference hit the
/// cube's top, t = 4.2. From the centre along +x: the intersection is left
/// through the cube's face, t = 0.8; the union through the ball, t = 1; the
/// difference never: along +x the ray is in the ball up to x = 1 and the
/// cube ends at x = 0.8, so it is never in the cube outside the ball, a
/// miss. Operands that bound no solid are errors at the directive.
#[test]
fn csg_traces_by_every_method_and_the_reference() {
    let d = temp_dir("csg");
    let objects = "ObjectBegin \"ball\"\nShape \"sphere\" \"float radius\" [ 1 ]\nObjectEnd\nObjectBegin \"cube\"\nShape \"trianglemesh\" \"point P\" [ -0.8 -0.8 -0.8  0.8 -0.8 -0.8  0.8 0.8 -0.8  -0.8 0.8 -0.8  -0.8 -0.8 0.8  0.8 -0.8 0.8  0.8 0.8 0.8  -0.8 0.8 0.8 ] \"integer indices\" [ 0 2 1  0 3 2  4 5 6  4 6 7  0 1 5  0 5 4  1 2 6  1 6 5  2 3 7  2 7 6  3 0 4  3 4 7 ]\nObjectEnd\n";
    let rays = write(
        &d,
        "r.csv",
        "ox,oy,oz,dx,dy,dz,tmax\n0,0,5,0,0,-1,inf\n0.7,0.7,5,0,0,-1,inf\n0,0,0,1,0,0,inf\n",
    );
    let low = 5.0 - 0.02f64.sqrt();
    for (op, expect) in [
        ("intersection", [Some(4.2f64), Some(low), Some(0.8)]),
        ("union", [Some(4.0), Some(4.2), Some(1.0)]),
        ("difference", [None, Some(4.2), None]),
    ] {
        let operands = if op == "difference" {
            "[ \"cube\" \"ball\" ]"
        } else {
            "[ \"ball\" \"cube\" ]"
        };
        let scene = write(
            &d,
            &format!("{op}.pbrt"),
            &format!("WorldBegin\n{objects}Shape \"csg\" \"string operation\" \"{op}\" \"string operands\" {operands}\n"),
        );
        for m in ["qform", "textbook", "watertight", "certified", "reference"] {
            let got: Vec<Option<f64>> = traced(&scene, &rays, m)
                .into_iter()
                .map(|h| h.map(|(t, _)| t))
                .collect();
            assert_eq!(got.len(), 3, "{op} {m}");
            for (g, e) in got.iter().zip(&expect) {
                match (g, e) {
                    // within 4 ulps of the exact value
                    (Some(g), Some(e)) => {
                        assert!(
                            (g - e).abs() <= 4.0 * f64::from(f32::EPSILON) * e,
                            "{op} {m}: {got:?}"
                        )
                    }
                    (None, None) => {}
                    _ => panic!("{op} {m}: {got:?}, expected {expect:?}"),
                }
            }
        }
    }
    for (shape, needle) in [
        (
            "Shape \"csg\" \"string operation\" \"xor\" \"string operands\" [ \"ball\" \"cube\" ]",
            "\"operation\" is \"xor\": union, intersection or difference",
        ),
        (
            "Shape \"csg\" \"string operation\" \"union\" \"string operands\" [ \"ball\" ]",
            "\"operands\" names 1 objects: it takes two",
        ),
        (
            "Shape \"csg\" \"string operation\" \"union\" \"string operands\" [ \"ball\" \"box\" ]",
            "no object \"box\"",
        ),
        (
            "ObjectBegin \"tube\"\nShape \"cylinder\"\nObjectEnd\nShape \"csg\" \"string operation\" \"union\" \"string operands\" [ \"ball\" \"tube\" ]",
            "operand \"tube\" is not a closed solid: a cylinder alone bounds no solid",
        ),
        (
            "ObjectBegin \"lid\"\nShape \"trianglemesh\" \"point P\" [ 0 0 0 1 0 0 0 1 0 ] \"integer indices\" [ 0 1 2 ]\nObjectEnd\nShape \"csg\" \"string operation\" \"union\" \"string operands\" [ \"ball\" \"lid\" ]",
            "operand \"lid\" is not a closed solid: its trianglemesh is not a closed mesh",
        ),
    ] {
        let bad = write(&d, "bad.pbrt", &format!("WorldBegin\n{objects}{shape}\n"));
        fails_with(bin().arg("trace").arg(&bad).arg("--rays").arg(&rays), needle);
    }
}

/// A csg shape as an operand of another: (a unit ball minus a ball of
/// radius 0.5 at z = 1) united with a ball of radius 0.2. Down the axis the
/// bite's floor is the small ball's bottom, z = 0.5, t = 4.5 (its primitive
/// 1); at x = 0.9 the unit ball's top, z = √0.19; from inside at z = 0.3
/// going down, the way out is the unit ball's bottom, t = 1.3.
#[test]
fn csg_nests() {
    let d = temp_dir("csg-nest");
    let scene = write(
        &d,
        "nest.pbrt",
        "WorldBegin\nObjectBegin \"ball\"\nShape \"sphere\" \"float radius\" [ 1 ]\nObjectEnd\nObjectBegin \"small\"\nTranslate 0 0 1\nShape \"sphere\" \"float radius\" [ 0.5 ]\nObjectEnd\nObjectBegin \"bite\"\nShape \"csg\" \"string operation\" \"difference\" \"string operands\" [ \"ball\" \"small\" ]\nObjectEnd\nObjectBegin \"core\"\nShape \"sphere\" \"float radius\" [ 0.2 ]\nObjectEnd\nShape \"csg\" \"string operation\" \"union\" \"string operands\" [ \"bite\" \"core\" ]\n",
    );
    let rays = write(
        &d,
        "r.csv",
        "ox,oy,oz,dx,dy,dz,tmax\n0,0,5,0,0,-1,inf\n0.9,0,5,0,0,-1,inf\n0,0,0.3,0,0,-1,inf\n",
    );
    let expect = [(4.5f64, 1u32), (5.0 - 0.19f64.sqrt(), 0), (1.3, 0)];
    for m in ["qform", "certified", "reference"] {
        let got: Vec<(f64, u32)> = traced(&scene, &rays, m)
            .into_iter()
            .map(|h| h.unwrap_or_else(|| panic!("{m}: a miss")))
            .collect();
        assert_eq!(got.len(), 3, "{m}");
        for ((t, p), (te, pe)) in got.iter().zip(&expect) {
            assert_eq!(p, pe, "{m}: {got:?}");
            assert!(
                (t - te).abs() <= 4.0 * f64::from(f32::EPSILON) * te,
                "{m}: {got:?}"
            );
        }
    }
}

/// Capped cylinders and cones as operands: a can (a cylinder of radius 0.5,
/// z from −1.5 to 1.5, with a disk at each end) and a cone (height 2,
/// radius 1, with its base disk), against the unit ball. The ball minus
/// the can: the axis runs inside the can, a miss; at x = 0.6 the ball's
/// top, t = 4.2; along +x, the ball, t = 4. The ball with the can: the
/// can's top cap, t = 3.5, at the axis and at x = 0.4; the ball at x = 0.6.
/// The cone and the ball: down the axis the ball's top (inside the cone),
/// t = 4; at x = 0.6 both surfaces at z = 0.8, t = 4.2; along +x in the
/// base's plane, both at x = −1, t = 4; at x = 0.4 the ball's top, t = 5 −
/// √0.84; up the axis the cone's base, t = 5; at x = 0.3 the ball's top,
/// t = 5 − √0.91. A cylinder without its caps is refused.
#[test]
fn csg_takes_capped_cylinders_and_cones() {
    let d = temp_dir("csg-capped");
    let objects = "ObjectBegin \"ball\"\nShape \"sphere\" \"float radius\" [ 1 ]\nObjectEnd\nObjectBegin \"can\"\nShape \"cylinder\" \"float radius\" [ 0.5 ] \"float zmin\" [ -1.5 ] \"float zmax\" [ 1.5 ]\nShape \"disk\" \"float radius\" [ 0.5 ] \"float height\" [ -1.5 ]\nShape \"disk\" \"float radius\" [ 0.5 ] \"float height\" [ 1.5 ]\nObjectEnd\nObjectBegin \"cone\"\nShape \"cone\" \"float radius\" [ 1 ] \"float height\" [ 2 ]\nShape \"disk\" \"float radius\" [ 1 ]\nObjectEnd\n";
    let rays = "ox,oy,oz,dx,dy,dz,tmax\n0,0,5,0,0,-1,inf\n0.6,0,5,0,0,-1,inf\n-5,0,0,1,0,0,inf\n0.4,0,5,0,0,-1,inf\n0,0,-5,0,0,1,inf\n0.3,0,5,0,0,-1,inf\n";
    let rays = write(&d, "r.csv", rays);
    let cone = 5.0 - 0.91f64.sqrt();
    for (op, operands, expect) in [
        (
            "difference",
            "[ \"ball\" \"can\" ]",
            [None, Some(4.2), Some(4.0), None, None, None],
        ),
        (
            "union",
            "[ \"ball\" \"can\" ]",
            [
                Some(3.5),
                Some(4.2),
                Some(4.0),
                Some(3.5),
                Some(3.5),
                Some(3.5),
            ],
        ),
        (
            "intersection",
            "[ \"cone\" \"ball\" ]",
            [
                Some(4.0),
                Some(5.0 - 0.64f64.sqrt()),
                Some(4.0),
                Some(5.0 - 0.84f64.sqrt()),
                Some(5.0),
                Some(cone),
            ],
        ),
    ] {
        let scene = write(
            &d,
            &format!("{op}.pbrt"),
            &format!("WorldBegin\n{objects}Shape \"csg\" \"string operation\" \"{op}\" \"string operands\" {operands}\n"),
        );
        for m in ["qform", "hearn-baker-qform", "certified", "reference"] {
            let got: Vec<Option<f64>> = traced(&scene, &rays, m)
                .into_iter()
                .map(|h| h.map(|(t, _)| t))
                .collect();
            assert_eq!(got.len(), expect.len(), "{op} {m}");
            for (g, e) in got.iter().zip(&expect) {
                match (g, e) {
                    (Some(g), Some(e)) => assert!(
                        (g - e).abs() <= 4.0 * f64::from(f32::EPSILON) * e,
                        "{op} {m}: {got:?}, expected {expect:?}"
                    ),
                    (None, None) => {}
                    _ => panic!("{op} {m}: {got:?}, expected {expect:?}"),
                }
            }
        }
    }
    // the primitives: the ball 0, then the can's cylinder 1, bottom cap 2,
    // top cap 3; down the axis, the union's top is the top cap
    for m in ["qform", "reference"] {
        let first = traced(&d.join("union.pbrt"), &rays, m)[0];
        assert_eq!(first.map(|h| h.1), Some(3), "{m}: {first:?}");
    }
    let bad = write(
        &d,
        "open.pbrt",
        &format!("WorldBegin\n{}Shape \"csg\" \"string operation\" \"union\" \"string operands\" [ \"ball\" \"can\" ]\n", objects.replace("Shape \"disk\" \"float radius\" [ 0.5 ] \"float height\" [ 1.5 ]\n", "")),
    );
    fails_with(
        bin().arg("trace").arg(&bad).arg("--rays").arg(&rays),
        "operand \"can\" is not a closed solid: a cylinder alone bounds no solid",
    );
}

/// `certified` answers what the reference answers on every real scene of
/// tests/data ([`REAL_SCENES`]): `ulpray diff` on 32×32 camera rays
/// with a `t` tolerance of half an ulp (the correct rounding's largest
/// distance from the exact `t`) counts no wrong hit or miss, no wrong
/// primitive and no `t` off for it; `watertight`, on the same rays, has
/// `t` off on most scenes, so the count is not vacuous.
#[test]
fn certified_is_the_reference_on_every_real_scene() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data");
    let mut watertight_off = 0;
    for s in REAL_SCENES {
        let o = succeeds(
            bin()
                .arg("diff")
                .arg(root.join(s))
                .args(["--res", "32x32", "--ulps", "0.5"]),
        );
        let out = String::from_utf8_lossy(&o.stdout).into_owned();
        let row = |method: &str| -> Vec<u64> {
            let line = out
                .lines()
                .find(|l| l.split_whitespace().next() == Some(method))
                .unwrap_or_else(|| panic!("{s}: no {method} row in\n{out}"));
            line.split_whitespace()
                .skip(1)
                .map(|x| x.parse().unwrap())
                .collect()
        };
        assert!(out.contains("1024 rays (0 left undecided"), "{s}:\n{out}");
        assert_eq!(row("certified"), vec![0, 0, 0, 0], "{s}:\n{out}");
        watertight_off += row("watertight")[2];
    }
    assert!(watertight_off > 1000, "{watertight_off}");
}

/// The switches that pin the suite's passes to one kind of machine are
/// checked: an unknown `ULPRAY_SIMD` or `ULPRAY_EMBREE_ISA`, or an
/// instruction set the machine lacks, is an error that names it, not a
/// silent fallback to the machine's choice; `embree-isas` lists SSE2 (the
/// x86-64 baseline) among what Embree can be pinned to.
#[test]
fn unknown_simd_and_embree_isa_settings_are_errors() {
    let d = temp_dir("isa");
    let scene = write(&d, "s.pbrt", "WorldBegin\nShape \"sphere\"\n");
    let rays = write(&d, "r.csv", "ox,oy,oz,dx,dy,dz\n0,0,-5,0,0,1\n");
    fails_with(
        bin()
            .env("ULPRAY_SIMD", "avx9")
            .arg("trace")
            .arg(&scene)
            .arg("--rays")
            .arg(&rays),
        "ULPRAY_SIMD is \"avx9\"",
    );
    fails_with(
        bin()
            .env("ULPRAY_EMBREE_ISA", "avx3")
            .arg("trace")
            .arg(&scene)
            .arg("--rays")
            .arg(&rays)
            .args(["--method", "embree"]),
        "ULPRAY_EMBREE_ISA is \"avx3\", not an Embree instruction set",
    );
    // one the machine lacks is refused by every command, not only by those
    // that make a device (`diff` would leave Embree out of its table)
    let listed = succeeds(bin().env_remove("ULPRAY_EMBREE_ISA").arg("embree-isas"));
    let listed = stdout(&listed);
    let missing = ["avx512", "avx2", "avx", "sse4.2"]
        .into_iter()
        .find(|isa| !listed.lines().any(|l| l == *isa));
    if let Some(isa) = missing {
        fails_with(
            bin()
                .env("ULPRAY_EMBREE_ISA", isa)
                .arg("trace")
                .arg(&scene)
                .arg("--rays")
                .arg(&rays),
            "which this machine lacks",
        );
    }
    let o = succeeds(bin().env_remove("ULPRAY_EMBREE_ISA").arg("embree-isas"));
    assert!(stdout(&o).lines().any(|l| l == "sse2"), "{}", stdout(&o));
}

/// A reader that closes the pipe early (`ulpray trace … | head -1`) ends
/// the process quietly, by SIGPIPE, as it ends other command-line tools:
/// it was a panic in the next print (exit status 101).
#[cfg(unix)]
#[test]
fn a_closed_pipe_ends_the_process_quietly() {
    use std::io::{BufRead, BufReader};
    use std::os::unix::process::ExitStatusExt;
    use std::process::Stdio;
    let d = temp_dir("pipe");
    let mut rays = String::from("ox,oy,oz,dx,dy,dz\n");
    for i in 0..200_000 {
        rays.push_str(&format!("{},0,5,0,0,-1\n", f64::from(i) * 1e-6));
    }
    let rays = write(&d, "many.csv", &rays);
    let mut child = bin()
        .args(["trace", "scenes/default.pbrt", "--rays"])
        .arg(&rays)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut first = String::new();
    BufReader::new(child.stdout.take().unwrap())
        .read_line(&mut first)
        .unwrap();
    assert!(first.starts_with("ray,hit,"), "{first}");
    // the pipe is closed here, with 200,000 rows still to write
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!err.contains("panicked"), "{err}");
    assert_eq!(
        out.status.signal(),
        Some(libc_sigpipe()),
        "{:?}",
        out.status
    );
}

/// SIGPIPE's number on Linux and the BSDs.
#[cfg(unix)]
fn libc_sigpipe() -> i32 {
    13
}

/// `ulpray judge`: the reference's own answers are judged right; answers
/// with one planted error of each kind have each counted once (and the
/// other triangle at a shared edge is right); columns left out are not
/// judged; Embree's hits and `t` are right within 4 ulps; `--max-wrong` sets
/// the exit status, `-o` writes the wrong rays as a rays file; bad answers
/// are positioned errors.
#[test]
fn judge_counts_each_kind_of_wrong_answer() {
    let d = temp_dir("judge");
    // shape 1 a ball below the origin, shape 2 a square at z = 0 whose two
    // triangles share the diagonal x = y
    let scene = write(
        &d,
        "s.pbrt",
        "WorldBegin\nAttributeBegin Translate 0 0 -3 Shape \"sphere\" \"float radius\" 1 AttributeEnd\nShape \"trianglemesh\" \"point P\" [-1 -1 0  1 -1 0  1 1 0  -1 1 0] \"integer indices\" [0 1 2 0 2 3]\n",
    );
    let rays = write(
        &d,
        "r.csv",
        "ox,oy,oz,dx,dy,dz\n0.5,-0.5,5,0,0,-1\n0.25,0.25,5,0,0,-1\n3,3,5,0,0,-1\n0,0,-10,0,0,1\n-0.5,0.5,5,0,0,-1\n0.1,0,5,0,0,-1\n0.3,-0.2,5,0,0,-1\n5,5,5,0,0,-1\n0.6,-0.3,5,0,0,-1\n",
    );
    let exact = stdout(&succeeds(
        bin()
            .arg("trace")
            .arg(&scene)
            .arg("--rays")
            .arg(&rays)
            .args(["--method", "reference"]),
    ));
    let judge = |answers: &Path, extra: &[&str]| {
        bin()
            .arg("judge")
            .arg(&scene)
            .arg("--rays")
            .arg(&rays)
            .arg("--answers")
            .arg(answers)
            .args(extra)
            .output()
            .unwrap()
    };
    let count = |out: &str, kind: &str| -> usize {
        let row = out
            .lines()
            .find(|l| l.starts_with(&format!("| {kind} |")))
            .unwrap_or_else(|| panic!("no {kind} row in {out}"));
        row.trim_end_matches(" |")
            .rsplit(' ')
            .next()
            .unwrap()
            .parse()
            .unwrap()
    };
    let right = write(&d, "right.csv", &exact);
    let o = judge(&right, &["--max-wrong", "0"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(count(&stdout(&o), "any"), 0, "{}", stdout(&o));
    // one planted error a row
    let mut rows: Vec<Vec<String>> = exact
        .lines()
        .map(|l| l.split(',').map(String::from).collect())
        .collect();
    assert_eq!(rows[1][1], "1");
    assert_eq!((rows[2][12].as_str(), rows[5][12].as_str()), ("0", "1"));
    rows[1] = format!("0{}", ",".repeat(12))
        .split(',')
        .map(String::from)
        .collect();
    rows[1][1] = "0".into();
    rows[3] = rows[6].clone();
    rows[3][0] = "2".into();
    rows[4][11] = "2".into();
    rows[5][12] = "0".into();
    rows[2][12] = "1".into();
    let t: f32 = rows[6][2].parse().unwrap();
    rows[6][2] = (t + 100.0 * (t.next_up() - t)).to_string();
    let x: f32 = rows[7][3].parse().unwrap();
    rows[7][3] = (x + 0.01).to_string();
    rows[9][6..9].clone_from_slice(&["0.1".into(), "0".into(), "1".into()]);
    let planted: String = rows.iter().map(|r| r.join(",") + "\n").collect();
    let planted = write(&d, "planted.csv", &planted);
    let wrong = d.join("wrong.csv");
    let o = judge(
        &planted,
        &["-o", wrong.to_str().unwrap(), "--max-wrong", "7"],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let out = stdout(&o);
    for kind in [
        "false hit",
        "false miss",
        "shape",
        "triangle",
        "t",
        "point",
        "normal",
    ] {
        assert_eq!(count(&out, kind), 1, "{kind}: {out}");
    }
    assert_eq!(count(&out, "any"), 7, "{out}");
    let back = ulpray::trace::read_rays_file(&wrong).unwrap();
    assert_eq!(back.len(), 7);
    fails_with(
        bin()
            .arg("judge")
            .arg(&scene)
            .arg("--rays")
            .arg(&rays)
            .arg("--answers")
            .arg(&planted)
            .args(["--max-wrong", "6"]),
        "7 rays are wrong, more than --max-wrong 6",
    );
    // only ray, hit and t given: the others are not judged
    let short: String = rows.iter().map(|r| r[..3].join(",") + "\n").collect();
    let o = judge(&write(&d, "short.csv", &short), &[]);
    let out = stdout(&o);
    assert!(out.contains("judged: hit, t;"), "{out}");
    assert_eq!(
        (count(&out, "shape"), count(&out, "point"), count(&out, "t")),
        (0, 0, 1),
        "{out}"
    );
    // Embree, judged within 4 ulps
    let embree = stdout(&succeeds(
        bin()
            .arg("trace")
            .arg(&scene)
            .arg("--rays")
            .arg(&rays)
            .args(["--method", "embree"]),
    ));
    // (the point is judged too, and a t one ulp off moves it by an ulp of
    // t along the ray: many ulps of a point near the origin, under the
    // kernels whose t is not the nearest)
    let o = judge(&write(&d, "embree.csv", &embree), &[]);
    let out = stdout(&o);
    for kind in ["false hit", "false miss", "shape", "triangle", "t"] {
        assert_eq!(count(&out, kind), 0, "Embree, {kind}: {out}");
    }
    // bad answers
    let fewer: String = exact.lines().take(5).map(|l| format!("{l}\n")).collect();
    for (file, text, needle) in [
        ("fewer.csv", fewer, "4 answers for 9 rays"),
        (
            "bad.csv",
            exact.replacen("\n1,1,", "\n1,1,x", 1),
            "bad.csv:3: t 'x",
        ),
        (
            "unknown.csv",
            exact.replacen(",2,0\n", ",9,0\n", 1),
            "names shape 9, which the scene does not have",
        ),
    ] {
        fails_with(
            bin()
                .arg("judge")
                .arg(&scene)
                .arg("--rays")
                .arg(&rays)
                .arg("--answers")
                .arg(write(&d, file, &text)),
            needle,
        );
    }
}

/// `ulpray judge` on what a hostile or a careful renderer gives: a NaN `t`
/// or point and a zero or NaN normal are wrong; the other triangle of a
/// shared edge is right inside an instance, the other mesh of a shared
/// edge is right, and without a `prim` column the other triangle's normal
/// is right; a duplicate column, a point given in part, a miss with a
/// value, a `u` that is not a number are positioned errors, and so is a
/// shape the scene lacks; a bad `--angle` is a usage error.
#[test]
fn judge_refuses_garbage_and_accepts_ties() {
    let d = temp_dir("judge-hostile");
    let run = |scene: &str, rays: &str, answers: &str, extra: &[&str]| {
        let n = N_JUDGE.fetch_add(1, Ordering::Relaxed);
        let s = write(&d, &format!("s{n}.pbrt"), scene);
        let r = write(&d, &format!("r{n}.csv"), rays);
        let a = write(&d, &format!("a{n}.csv"), answers);
        bin()
            .arg("judge")
            .arg(&s)
            .arg("--rays")
            .arg(&r)
            .arg("--answers")
            .arg(&a)
            .args(extra)
            .output()
            .unwrap()
    };
    static N_JUDGE: AtomicUsize = AtomicUsize::new(0);
    let count = |out: &str, kind: &str| -> usize {
        let row = out
            .lines()
            .find(|l| l.starts_with(&format!("| {kind} |")))
            .unwrap();
        row.trim_end_matches(" |")
            .rsplit(' ')
            .next()
            .unwrap()
            .parse()
            .unwrap()
    };
    let sphere = "WorldBegin\nShape \"sphere\" \"float radius\" 1\n";
    let ray = "ox,oy,oz,dx,dy,dz\n0,0,-5,0,0,1\n";
    for (answers, kind) in [
        ("ray,hit,t\n0,1,NaN\n", "t"),
        ("ray,hit,px,py,pz\n0,1,NaN,NaN,NaN\n", "point"),
        ("ray,hit,nx,ny,nz\n0,1,0,0,0\n", "normal"),
        ("ray,hit,nx,ny,nz\n0,1,NaN,0,-1\n", "normal"),
        ("ray,hit,nx,ny,nz\n0,1,inf,0,-1\n", "normal"),
    ] {
        let o = run(sphere, ray, answers, &["--angle", "0"]);
        assert!(o.status.success(), "{}", stderr(&o));
        assert_eq!(count(&stdout(&o), kind), 1, "{answers}: {}", stdout(&o));
    }
    let right = run(
        sphere,
        ray,
        "ray,hit,t,nx,ny,nz\n0,1,4,0,0,1\n",
        &["--max-wrong", "0"],
    );
    assert!(
        right.status.success(),
        "a flipped normal is right: {}",
        stdout(&right)
    );
    // ties: the other triangle in an instance, the other mesh, the other
    // triangle's normal on a folded mesh when no triangle is named
    let quad = "Shape \"trianglemesh\" \"point P\" [0 0 0 1 0 0 1 1 0 0 1 0] \"integer indices\" [0 1 2 0 2 3]";
    let diagonal = "ox,oy,oz,dx,dy,dz\n0.25,0.25,-3,0,0,1\n";
    let o = run(
        &format!("WorldBegin\nObjectBegin \"q\"\n{quad}\nObjectEnd\nObjectInstance \"q\"\n"),
        diagonal,
        "ray,hit,t,shape,prim\n0,1,3,2,1\n",
        &["--max-wrong", "0"],
    );
    assert!(o.status.success(), "{}{}", stdout(&o), stderr(&o));
    let two = "WorldBegin\nShape \"trianglemesh\" \"point P\" [0 0 0 1 1 0 1 0 0] \"integer indices\" [0 1 2]\nShape \"trianglemesh\" \"point P\" [0 0 0 1 1 0 0 1 0] \"integer indices\" [0 1 2]\n";
    for shape in ["1", "2"] {
        let o = run(
            two,
            diagonal,
            &format!("ray,hit,t,shape,prim\n0,1,3,{shape},0\n"),
            &["--max-wrong", "0"],
        );
        assert!(
            o.status.success(),
            "shape {shape}: {}{}",
            stdout(&o),
            stderr(&o)
        );
    }
    let folded = "WorldBegin\nShape \"trianglemesh\" \"point P\" [0 0 0 1 0 0.2 1 1 1 0 1 0.7] \"integer indices\" [0 1 2 0 2 3]\n";
    let across = "ox,oy,oz,dx,dy,dz\n0.125,-0.625,-2.5,0.125,0.375,1\n";
    let n1 = (glam::Vec3::new(1.0, 1.0, 1.0).cross(glam::Vec3::new(0.0, 1.0, 0.7))).normalize();
    let n0 = (glam::Vec3::new(1.0, 0.0, 0.2).cross(glam::Vec3::new(1.0, 1.0, 1.0))).normalize();
    for n in [n0, n1] {
        let o = run(
            folded,
            across,
            &format!("ray,hit,t,nx,ny,nz\n0,1,3,{},{},{}\n", n.x, n.y, n.z),
            &["--max-wrong", "0"],
        );
        assert!(o.status.success(), "{n:?}: {}{}", stdout(&o), stderr(&o));
    }
    // garbage
    for (answers, needle) in [
        ("ray,hit,hit\n0,1,0\n", "a.csv:1: column 'hit' given twice"),
        (
            "ray,hit,px,py\n0,1,0,0\n",
            ":1: the header gives px and py of px,py,pz",
        ),
        (
            "ray,hit,px,py,pz\n0,1,999,999,\n",
            ":2: px,py,pz are given in part",
        ),
        (
            "ray,hit,nx,ny,nz\n0,0,0,0,1\n",
            ":2: a miss with a value in nx",
        ),
        (
            "ray,hit,t,u,v\n0,1,4,0,xyz\n",
            ":2: v 'xyz' is not a number",
        ),
        (
            "# a comment\nray,hit,t,shape\n0,1,4,9\n",
            ":3: the answer to ray 0 names shape 9",
        ),
    ] {
        let o = run(sphere, ray, answers, &[]);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(1), "{answers}: {err}");
        let needle = needle.trim_start_matches("a.csv");
        assert!(
            err.contains(needle),
            "{answers}: expected '{needle}' in {err}"
        );
    }
    let o = run(sphere, ray, "ray,hit\n0,1\n", &["--angle", "-1"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
}

/// `ulpray judge --cases`: a `report --export` folder answered by the
/// reference is judged right case by case, with one planted false miss
/// counted in its family's row; a case without answers is listed, not
/// judged; the program's `# seconds:` gives its time a ray; ulpray's own
/// methods are judged beside it on the same columns; `--max-wrong` sets
/// the exit status and `-o` writes the wrong rays by case; a bad time
/// line, a folder that answers nothing and one without cases are errors.
#[test]
fn judge_takes_a_case_folder_family_by_family() {
    let d = temp_dir("judge-cases");
    let cases = d.join("cases");
    succeeds(
        bin()
            .args([
                "report",
                "--rays",
                "6",
                "--families",
                "far_origin,edge_vertex",
            ])
            .arg("--out")
            .arg(d.join("report"))
            .arg("--export")
            .arg(&cases),
    );
    let answers = d.join("answers");
    let mut planted = false;
    let mut stems = Vec::new();
    for family in ["far_origin", "edge_vertex"] {
        for s in pbrt_files(&cases.join(family)) {
            let stem = s.file_stem().unwrap().to_string_lossy().into_owned();
            stems.push(format!("{family}/{stem}"));
            // the cone is left unanswered
            if stem.starts_with("cone") {
                continue;
            }
            let mut exact = stdout(&succeeds(
                bin()
                    .arg("trace")
                    .arg(&s)
                    .arg("--rays")
                    .arg(s.with_extension("csv"))
                    .args(["--method", "reference"]),
            ));
            if family == "far_origin" && stem.starts_with("sphere") {
                // one hit answered as a miss
                let row = exact
                    .lines()
                    .find(|l| l.split(',').nth(1) == Some("1"))
                    .unwrap()
                    .to_string();
                let ray = row.split(',').next().unwrap();
                exact = exact.replace(&row, &format!("{ray},0{}", ",".repeat(11)));
                exact = format!("# seconds: 6e-7\n{exact}");
                planted = true;
            }
            if family == "edge_vertex" {
                // this program gives t alone on meshes
                exact = exact
                    .lines()
                    .map(|l| l.split(',').take(3).collect::<Vec<_>>().join(",") + "\n")
                    .collect();
            }
            write(&answers.join(family), &format!("{stem}.csv"), &exact);
        }
    }
    assert!(planted);
    let judge = |extra: &[&str]| {
        bin()
            .arg("judge")
            .arg("--cases")
            .arg(&cases)
            .arg("--answers-dir")
            .arg(&answers)
            .args(extra)
            .output()
            .unwrap()
    };
    let wrong = d.join("wrong");
    let o = judge(&[
        "--program",
        "mine",
        "--methods",
        "certified",
        "-o",
        wrong.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = stdout(&o);
    // | family | shape | answers | rays | undecided | exact hits | 7 kinds | any | t median | t p99 | t max | ns/ray |
    let row = |family: &str, shape: &str, program: &str| {
        case_row(&out, &format!("| {family} | {shape} | {program} |"))
    };
    let sphere = row("far_origin", "sphere", "mine");
    assert_eq!(sphere[3], "6", "{out}");
    assert_eq!(
        (sphere[7].as_str(), sphere[13].as_str()),
        ("1", "1"),
        "{out}"
    );
    // 6e-7 s over 6 rays
    assert_eq!(sphere[17], "100", "{out}");
    for (family, shape) in [
        ("far_origin", "cylinder"),
        ("edge_vertex", "mesh"),
        ("all", "all"),
    ] {
        let ours = row(family, shape, "certified");
        assert_eq!(ours[13], "0", "certified on {family}: {out}");
        assert_ne!(ours[17], "–", "{out}");
    }
    assert_eq!(row("far_origin", "cylinder", "mine")[13], "0", "{out}");
    assert_eq!(row("all", "all", "mine")[13], "1", "{out}");
    // the time is given only where every case gave it
    assert_eq!(row("all", "all", "mine")[17], "–", "{out}");
    // the mesh's answers give t alone: its point is not judged, and the
    // total's point is judged on only some of the rays
    assert_eq!(row("edge_vertex", "mesh", "mine")[11], "–", "{out}");
    assert_eq!(row("all", "all", "mine")[11], "0*", "{out}");
    assert!(
        out.contains("not answered, not judged (1): far_origin/cone-0"),
        "{out}"
    );
    assert!(!out.contains("| cone |"), "{out}");
    let back = ulpray::trace::read_rays_file(&wrong.join("far_origin/sphere-0.csv")).unwrap();
    assert_eq!(back.len(), 1);
    assert_eq!(std::fs::read_dir(&wrong).unwrap().count(), 1);
    let o = judge(&["--max-wrong", "0"]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("1 rays are wrong, more than --max-wrong 0"));
    // what would mix or overwrite: a program named as a method, an output
    // inside the inputs, an output folder holding an earlier run's files
    for (extra, needle) in [
        (
            vec!["--program", "certified", "--methods", "certified"],
            "the program is named 'certified'",
        ),
        (
            vec!["-o", cases.join("wrong").to_str().unwrap()],
            "would overwrite the input",
        ),
        (
            vec!["-o", wrong.to_str().unwrap()],
            "is a folder that is not empty",
        ),
    ] {
        let o = judge(&extra);
        assert_eq!(o.status.code(), Some(1), "{extra:?}: {}", stderr(&o));
        assert!(stderr(&o).contains(needle), "{extra:?}: {}", stderr(&o));
    }
    // bad input
    let sphere_csv = answers.join("far_origin/sphere-0.csv");
    let text = std::fs::read_to_string(&sphere_csv).unwrap();
    std::fs::write(&sphere_csv, text.replace("6e-7", "soon")).unwrap();
    for (c, a, needle) in [
        (&cases, &answers, "sphere-0.csv:1: '# seconds: soon'"),
        (&cases, &d.join("report"), "answers no case of"),
        (
            &answers.join("far_origin"),
            &answers,
            "no case (a report --export folder",
        ),
    ] {
        fails_with(
            bin()
                .arg("judge")
                .arg("--cases")
                .arg(c)
                .arg("--answers-dir")
                .arg(a),
            needle,
        );
    }
    // --cases does not take a scene
    let o = bin()
        .arg("judge")
        .arg("s.pbrt")
        .arg("--cases")
        .arg(&cases)
        .arg("--answers-dir")
        .arg(&answers)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stems.len() > 3, "{stems:?}");
}

/// scripts/judge-mitsuba.py end to end, where Mitsuba 3 is installed (it
/// needs the network for pip, so it is not in the ordinary suite):
/// `ULPRAY_MITSUBA_PYTHON=/path/to/venv/bin/python cargo test --release
/// --test cli -- --ignored mitsuba`. Every mapped case is judged, certified
/// has no disagreement on any, and Mitsuba's table is written.
#[test]
#[ignore = "needs Mitsuba 3 (pip install mitsuba==3.9.1) and ULPRAY_MITSUBA_PYTHON"]
fn mitsuba_is_judged_by_the_script() {
    let python = std::env::var("ULPRAY_MITSUBA_PYTHON").unwrap_or_else(|_| "python3".into());
    let d = temp_dir("mitsuba");
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let o = Command::new(&python)
        .arg(root.join("scripts/judge-mitsuba.py"))
        .args(["--rays", "20", "--families", "far_origin,edge_vertex,scale"])
        .arg("--work")
        .arg(&d)
        .arg("--ulpray")
        .arg(env!("CARGO_BIN_EXE_ulpray"))
        .output()
        .unwrap_or_else(|e| panic!("cannot run {python}: {e}"));
    assert!(o.status.success(), "{}{}", stdout(&o), stderr(&o));
    let table = std::fs::read_to_string(d.join("table.md")).unwrap();
    let all = |program: &str| case_row(&table, &format!("| all | all | {program} |"));
    let mitsuba = all("mitsuba-3.9.1");
    assert!(mitsuba[3].parse::<usize>().unwrap() > 100, "{table}");
    assert_eq!(all("certified")[13], "0", "{table}");
    assert!(table.contains("Not mapped"), "{table}");
}
