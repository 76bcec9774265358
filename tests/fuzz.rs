//! Fuzzing with a stable toolchain: a mutation fuzzer for each reader and
//! for shape construction, seeded with the project's scenes, with a time
//! limit per input. An input that panics, hangs or gives a hit that breaks
//! the trace contract (a `t` outside `(0, tmax]`, a point that is not finite,
//! a normal that is not unit) is a finding: it is written to
//! `tests/data/fuzz/` and fails the run; every file there is replayed by
//! `fuzz_findings_stay_fixed` on each `cargo test`.
//!
//! `cargo test --release --test fuzz -- --ignored --nocapture` runs each
//! target for 10⁶ inputs (`ULPRAY_FUZZ_INPUTS` to change it,
//! `ULPRAY_FUZZ_TARGETS=scene,ply` to run only some) and prints the figures
//! docs/reliability.md quotes; without `--ignored`, each runs 2,000.

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, OnceLock};
use std::time::{Duration, Instant};

use glam::Vec3;
use ulpray::geometry::Ray;
use ulpray::scene::{parse_source, Scene};
use ulpray::Method;

/// The crate's SplitMix64 stream, with the picks the mutators make.
struct Rng(ulpray::numeric::Rng);

impl Rng {
    fn new(seed: u64) -> Rng {
        Rng(ulpray::numeric::Rng::new(seed))
    }
    fn next(&mut self) -> u64 {
        self.0.next_u64()
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
    fn pick<'a, T>(&mut self, v: &'a [T]) -> &'a T {
        &v[self.below(v.len())]
    }
}

/// Numbers that break arithmetic: NaN, infinities, the ends of `f32`,
/// subnormals, zeros, negatives, past `f32`.
const EXTREME: &[&str] = &[
    "nan",
    "inf",
    "-inf",
    "3.4028235e38",
    "-3.4028235e38",
    "1e38",
    "-1e38",
    "1e39",
    "1e-45",
    "-1e-45",
    "1.2e-38",
    "1e-40",
    "0",
    "-0",
    "-1",
    "1",
    "2",
    "0.5",
    "1e20",
    "1e-20",
    "1e7",
    "16777217",
    "4294967296",
    "-2147483649",
    "360",
    "720",
    "-90",
];

/// Scene-file tokens the mutator inserts.
const TOKENS: &[&str] = &[
    "[",
    "]",
    "\"",
    "\n",
    " ",
    "#",
    "\\",
    "Shape",
    "Translate",
    "Scale",
    "Rotate",
    "Transform",
    "ConcatTransform",
    "LookAt",
    "CoordinateSystem",
    "CoordSysTransform",
    "AttributeBegin",
    "AttributeEnd",
    "TransformBegin",
    "TransformEnd",
    "ReverseOrientation",
    "WorldBegin",
    "WorldEnd",
    "Include \"x.pbrt\"",
    "Material \"matte\"",
    "AreaLightSource \"diffuse\"",
    "ObjectBegin \"o\"",
    "ObjectEnd",
    "ObjectInstance \"o\"",
    "\"sphere\"",
    "\"trianglemesh\"",
    "\"loopsubdiv\"",
    "\"catmullclark\"",
    "\"heightfield\"",
    "\"nurbs\"",
    "\"plymesh\"",
    "\"float radius\"",
    "\"point P\"",
    "\"integer indices\"",
    "\"integer levels\"",
    "\"float uv\"",
    "\"normal N\"",
    "\"float zmin\"",
    "\"float phimax\"",
    "\"integer nu\"",
    "\"integer nv\"",
    "\"float Pz\"",
    "\"float alpha\"",
    "\"string scheme\"",
    "\"bool x\"",
    "\u{feff}",
    "\u{0}",
    "\r",
    "é",
    "\u{2028}",
];

fn mutate(rng: &mut Rng, seeds: &[Vec<u8>], dict: &[&str]) -> Vec<u8> {
    let mut v = rng.pick(seeds).clone();
    for _ in 0..1 + rng.below(4) {
        let at = rng.below(v.len() + 1);
        match rng.below(7) {
            0 if !v.is_empty() => {
                let i = at.min(v.len() - 1);
                v[i] ^= 1 << rng.below(8);
            }
            1 if !v.is_empty() => {
                let i = at.min(v.len() - 1);
                v[i] = rng.next() as u8;
            }
            2 => {
                let t = rng.pick(dict).as_bytes().to_vec();
                v.splice(at..at, t);
            }
            3 => {
                let end = (at + 1 + rng.below(64)).min(v.len());
                v.drain(at.min(end)..end);
            }
            4 => {
                let end = (at + 1 + rng.below(64)).min(v.len());
                let part = v[at.min(end)..end].to_vec();
                v.splice(at..at, part);
            }
            5 => {
                // a number replaced by an extreme one
                let t = rng.pick(EXTREME).as_bytes().to_vec();
                let start = v[..at].iter().rposition(|b| !b"0123456789.-+e".contains(b));
                let start = start.map_or(0, |s| s + 1);
                let end = at
                    + v[at..]
                        .iter()
                        .take_while(|b| b"0123456789.-+e".contains(b))
                        .count();
                v.splice(start..end, t);
            }
            _ => {
                // splice the start of this input with the end of another
                let other = rng.pick(seeds);
                let cut = rng.below(other.len() + 1);
                v.truncate(at);
                v.extend_from_slice(&other[cut..]);
            }
        }
    }
    v
}

/// What one input did wrong, if anything.
/// `Ok(true)`: the input was accepted (and its answers checked);
/// `Ok(false)`: refused with a clean error.
type Check = fn(&[u8]) -> Result<bool, String>;

/// Makes the next input from the seeds and the dictionary.
type Generate = fn(&mut Rng, &[Vec<u8>], &[&str]) -> Vec<u8>;

/// A shape scene: a seed's template (a shape, a transform) with a fresh
/// extreme number for every parameter, mutated once in four.
fn shape_input(rng: &mut Rng, seeds: &[Vec<u8>], dict: &[&str]) -> Vec<u8> {
    let template = String::from_utf8_lossy(&seeds[rng.below(seeds.len())]).into_owned();
    let filled: String = template
        .split('R')
        .enumerate()
        .map(|(i, s)| {
            if i == 0 {
                s.to_string()
            } else {
                format!("{}{s}", rng.pick(EXTREME))
            }
        })
        .collect();
    let v = filled.into_bytes();
    if rng.below(4) == 0 {
        mutate(rng, &[v], dict)
    } else {
        v
    }
}

/// The trace contract on the hits of a few rays through the scene, by a
/// few methods (and the reference on one ray in 16 of the inputs).
fn check_scene(scene: &Scene, rng_seed: u64) -> Result<(), String> {
    let mut rng = Rng::new(rng_seed);
    let c = scene
        .primitives
        .first()
        .map(|p| p.shape.world_bound())
        .filter(|b| b.min.is_finite() && b.max.is_finite())
        .map_or(Vec3::ZERO, |b| (b.min + b.max) * 0.5);
    for k in 0..4 {
        let pick = |rng: &mut Rng| rng.pick(EXTREME).parse::<f32>().unwrap_or(1.0);
        let o = if k < 2 {
            c + Vec3::new(0.3, -0.2, -5.0) * (1.0 + k as f32)
        } else {
            Vec3::new(pick(&mut rng), pick(&mut rng), pick(&mut rng))
        };
        let d = if k % 2 == 0 {
            c - o
        } else {
            Vec3::new(pick(&mut rng), pick(&mut rng), pick(&mut rng))
        };
        let r = Ray::new(o, d);
        if !r.is_valid() {
            continue;
        }
        for m in [
            Method::QForm,
            Method::F64QForm,
            Method::Interval,
            Method::Watertight,
        ] {
            if let Some((_, h)) = scene.intersect(&r, m) {
                if !(h.t > 0.0 && h.t <= r.tmax) {
                    return Err(format!("{}: t = {} for {r:?}", m.name(), h.t));
                }
                if !h.dg.p.is_finite() {
                    return Err(format!("{}: p = {} for {r:?}", m.name(), h.dg.p));
                }
                let n = h.dg.n.length();
                if (n - 1.0).abs() > 1e-3 {
                    return Err(format!("{}: |n| = {n} for {r:?}", m.name()));
                }
            }
            let _ = scene.intersect_p(&r, m, ulpray::ShapeId::NONE);
        }
        if rng_seed.is_multiple_of(16) && k == 0 {
            let _ = ulpray::verify::scene_reference(scene, &r);
        }
    }
    Ok(())
}

fn scene_target(input: &[u8]) -> Result<bool, String> {
    let text = String::from_utf8_lossy(input);
    match parse_source(&text, "fuzz.pbrt", Path::new("tests/data/pbrt-v3")) {
        Err(e) => {
            if e.to_string().is_empty() {
                return Err("an error without a message".into());
            }
            Ok(false)
        }
        Ok(scene) => {
            let seed = input
                .iter()
                .fold(7u64, |h, &b| h.wrapping_mul(31).wrapping_add(b as u64));
            check_scene(&scene, seed)?;
            let _ = scene.refinement_errors();
            Ok(true)
        }
    }
}

fn rays_target(input: &[u8]) -> Result<bool, String> {
    let text = String::from_utf8_lossy(input);
    let Ok(rays) = ulpray::trace::read_rays(&text) else {
        return Ok(false);
    };
    for r in rays {
        if !r.is_valid() || r.tmax.is_nan() || r.tmax <= 0.0 {
            return Err(format!("read_rays accepted {r:?}"));
        }
    }
    Ok(true)
}

fn ply_target(input: &[u8]) -> Result<bool, String> {
    let Ok(mesh) = ulpray::shapes::parse_ply(input) else {
        return Ok(false);
    };
    // and the mesh it describes is built or refused cleanly
    let m = ulpray::shapes::MeshData::new(
        "plymesh",
        mesh,
        ulpray::Transform::IDENTITY,
        false,
        ulpray::ShapeId(1),
    );
    Ok(m.is_ok())
}

/// Templates: each shape with its parameters, under each transform; every
/// `R` is a number to fill.
fn shape_seeds() -> Vec<Vec<u8>> {
    let shapes = [
        "\"sphere\" \"float radius\" [R] \"float zmin\" [R] \"float zmax\" [R] \"float phimax\" [R]",
        "\"cylinder\" \"float radius\" [R] \"float zmin\" [R] \"float zmax\" [R] \"float phimax\" [R]",
        "\"disk\" \"float height\" [R] \"float radius\" [R] \"float innerradius\" [R] \"float phimax\" [R]",
        "\"cone\" \"float height\" [R] \"float radius\" [R] \"float phimax\" [R]",
        "\"paraboloid\" \"float radius\" [R] \"float zmin\" [R] \"float zmax\" [R] \"float phimax\" [R]",
        "\"hyperboloid\" \"point p1\" [R R R] \"point p2\" [R R R] \"float phimax\" [R]",
        "\"trianglemesh\" \"point P\" [R R R 1 0 0 0 1 R] \"integer indices\" [0 1 2] \"float uv\" [R R 1 0 0 1]",
        "\"trianglemesh\" \"point P\" [0 0 0 R 0 0 0 R 0] \"integer indices\" [0 1 2] \"normal N\" [R R R 0 0 1 0 0 1]",
        "\"heightfield\" \"integer nu\" [2] \"integer nv\" [2] \"float Pz\" [R R R R]",
        "\"loopsubdiv\" \"point P\" [0 0 R 1 0 0 0 1 0 R R 1] \"integer indices\" [0 1 2 0 2 3 0 3 1 1 3 2] \"integer levels\" [2]",
        "\"loopsubdiv\" \"point P\" [0 0 R 1 0 0 0 1 0 R R 1] \"integer indices\" [0 1 2 0 2 3 0 3 1 1 3 2] \"integer levels\" [1] \"string scheme\" \"butterfly\"",
        "\"catmullclark\" \"point P\" [0 0 R 1 0 0 1 1 0 0 1 R] \"integer nvertices\" [4] \"integer indices\" [0 1 2 3] \"integer levels\" [2]",
        "\"nurbs\" \"integer nu\" [2] \"integer nv\" [2] \"integer uorder\" [2] \"integer vorder\" [2] \"float uknots\" [0 0 1 1] \"float vknots\" [0 0 1 1] \"float u0\" [0] \"float u1\" [1] \"float v0\" [0] \"float v1\" [1] \"point P\" [0 0 R 1 0 0 0 1 0 1 1 R]",
    ];
    let transforms = [
        "Translate R R R",
        "Scale R R R",
        "Rotate R R R R",
        "Scale R R R\nTranslate R R R",
        "",
    ];
    let mut out = Vec::new();
    for s in shapes {
        for t in transforms {
            out.push(format!("WorldBegin\n{t}\nShape {s}\n").into_bytes());
        }
    }
    out
}

fn scene_seeds() -> Vec<Vec<u8>> {
    let mut out = Vec::new();
    let mut stack = vec![PathBuf::from("tests/data"), PathBuf::from("scenes")];
    while let Some(d) = stack.pop() {
        let Ok(entries) = std::fs::read_dir(&d) else {
            continue;
        };
        let mut entries: Vec<PathBuf> = entries.flatten().map(|e| e.path()).collect();
        entries.sort();
        for p in entries {
            if p.is_dir() {
                stack.push(p);
            } else if p.extension().is_some_and(|e| e == "pbrt") {
                let bytes = std::fs::read(&p).unwrap();
                // the big meshes cost time, not coverage: their first 4 kB
                out.push(bytes[..bytes.len().min(4096)].to_vec());
            }
        }
    }
    out
}

fn ray_seeds() -> Vec<Vec<u8>> {
    vec![
        b"ox,oy,oz,dx,dy,dz\n0,0,-5,0,0,1\n1,2,3,-1,-2,-3\n".to_vec(),
        b"ox,oy,oz,dx,dy,dz,tmax\n# c\n0,0,-5,0,0,1,inf\n0,3,-5,0,0,1,2.5\n".to_vec(),
        b"\xef\xbb\xbfox,oy,oz,dx,dy,dz\r\n0,0,-5,0,0,1\r\n".to_vec(),
    ]
}

fn ply_seeds() -> Vec<Vec<u8>> {
    let ascii = b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nproperty float u\nproperty float v\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0 0 0\n1 0 0 1 0\n0 1 0 0 1\n3 0 1 2\n".to_vec();
    let mut binary = b"ply\nformat binary_little_endian 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\nelement face 2\nproperty list uchar int vertex_indices\nend_header\n".to_vec();
    for p in [
        [0f32, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [1.0, 1.0, 0.0],
        [0.0, 1.0, 0.0],
    ] {
        for x in p {
            binary.extend_from_slice(&x.to_le_bytes());
        }
    }
    for f in [[0i32, 1, 2], [0, 2, 3]] {
        binary.push(3);
        for i in f {
            binary.extend_from_slice(&i.to_le_bytes());
        }
    }
    let quad = String::from_utf8(ascii.clone())
        .unwrap()
        .replace("3 0 1 2\n", "4 0 1 2 1\n")
        .into_bytes();
    vec![ascii, binary, quad]
}

/// Where findings go.
fn findings_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/fuzz")
}

/// The input being run and when it started, for the watchdog.
struct Current {
    started_ms: AtomicU64,
    input: std::sync::Mutex<Vec<u8>>,
}

fn now_ms() -> u64 {
    static T0: OnceLock<Instant> = OnceLock::new();
    T0.get_or_init(Instant::now).elapsed().as_millis() as u64 + 1
}

/// Runs `target` on `inputs` mutated inputs; the figures: inputs, time,
/// findings (written out), the slowest input.
fn fuzz(
    name: &str,
    (target, generate): (Check, Generate),
    seeds: &[Vec<u8>],
    dict: &[&str],
    inputs: usize,
    limit: Duration,
) -> (usize, f64, Vec<String>, f64, usize) {
    let current = Arc::new(Current {
        started_ms: AtomicU64::new(0),
        input: std::sync::Mutex::new(Vec::new()),
    });
    let watch = current.clone();
    let tag = name.to_string();
    std::thread::spawn(move || loop {
        std::thread::sleep(Duration::from_millis(200));
        let s = watch.started_ms.load(Ordering::Relaxed);
        if s != 0 && now_ms() - s > limit.as_millis() as u64 {
            let input = watch.input.lock().map(|v| v.clone()).unwrap_or_default();
            let p = findings_dir().join(format!("{tag}-hang-{}.txt", hash(&input)));
            let _ = std::fs::create_dir_all(findings_dir());
            let _ = std::fs::write(&p, &input);
            eprintln!(
                "{tag}: an input ran past {limit:?}: written to {}",
                p.display()
            );
            std::process::exit(3);
        }
    });
    let prev = std::panic::take_hook();
    std::panic::set_hook(Box::new(|_| {}));
    let mut rng = Rng::new(0x5eed ^ hash(name.as_bytes()));
    let t0 = Instant::now();
    let mut findings = Vec::new();
    let mut slowest = 0f64;
    let mut accepted = 0;
    for _ in 0..inputs {
        let input = generate(&mut rng, seeds, dict);
        if let Ok(mut g) = current.input.lock() {
            g.clone_from(&input);
        }
        let t = Instant::now();
        current.started_ms.store(now_ms(), Ordering::Relaxed);
        let r = catch_unwind(AssertUnwindSafe(|| target(&input)));
        current.started_ms.store(0, Ordering::Relaxed);
        slowest = slowest.max(t.elapsed().as_secs_f64());
        let what = match r {
            Ok(Ok(true)) => {
                accepted += 1;
                continue;
            }
            Ok(Ok(false)) => continue,
            Ok(Err(e)) => e,
            Err(p) => format!(
                "panic: {}",
                p.downcast_ref::<String>()
                    .cloned()
                    .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
                    .unwrap_or_default()
            ),
        };
        let p = findings_dir().join(format!("{name}-{}.txt", hash(&input)));
        let _ = std::fs::create_dir_all(findings_dir());
        let _ = std::fs::write(&p, &input);
        findings.push(format!("{}: {what}", p.display()));
        if findings.len() >= 10 {
            break;
        }
    }
    std::panic::set_hook(prev);
    (
        inputs,
        t0.elapsed().as_secs_f64(),
        findings,
        slowest,
        accepted,
    )
}

fn hash(b: &[u8]) -> u64 {
    b.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, &x| {
        (h ^ x as u64).wrapping_mul(0x100_0000_01b3)
    })
}

fn inputs(default: usize) -> usize {
    std::env::var("ULPRAY_FUZZ_INPUTS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(default)
}

type Target = (
    &'static str,
    (Check, Generate),
    Vec<Vec<u8>>,
    Vec<&'static str>,
    Duration,
);

fn targets() -> Vec<Target> {
    let mut shape_dict: Vec<&str> = TOKENS.to_vec();
    shape_dict.extend(EXTREME);
    let rays_dict = vec![
        ",", "\n", "\r", "nan", "inf", "-inf", "0", "1e39", "1e-45", "#", "tmax", "-1",
    ];
    let ply_dict = vec![
        "\n",
        " ",
        "element",
        "property",
        "list",
        "uchar",
        "int",
        "float",
        "double",
        "end_header",
        "4294967295",
        "-1",
        "binary_big_endian",
        "ascii",
        "vertex",
        "face",
    ];
    vec![
        (
            "scene",
            (scene_target as Check, mutate as Generate),
            scene_seeds(),
            TOKENS.to_vec(),
            Duration::from_secs(20),
        ),
        (
            "rays",
            (rays_target, mutate),
            ray_seeds(),
            rays_dict,
            Duration::from_secs(2),
        ),
        (
            "ply",
            (ply_target, mutate),
            ply_seeds(),
            ply_dict,
            Duration::from_secs(5),
        ),
        (
            "shapes",
            (scene_target, shape_input),
            shape_seeds(),
            shape_dict,
            Duration::from_secs(20),
        ),
    ]
}

fn run_all(n: usize) {
    let mut all = Vec::new();
    // ULPRAY_FUZZ_TARGETS=scene,ply runs only those
    let only = std::env::var("ULPRAY_FUZZ_TARGETS").ok();
    for (name, target, seeds, dict, limit) in targets() {
        if only
            .as_ref()
            .is_some_and(|o| !o.split(',').any(|t| t == name))
        {
            continue;
        }
        let (count, secs, findings, slowest, accepted) =
            fuzz(name, target, &seeds, &dict, n, limit);
        println!(
            "{name}: {count} inputs ({accepted} accepted and their answers checked, the rest refused with an error) in {secs:.1} s ({:.1} µs each, the slowest {:.3} s), {} findings",
            secs * 1e6 / count.max(1) as f64,
            slowest,
            findings.len()
        );
        all.extend(findings);
    }
    assert!(all.is_empty(), "findings:\n{}", all.join("\n"));
}

/// Each target for 2,000 inputs, on every `cargo test`.
#[test]
fn fuzz_briefly() {
    run_all(inputs(2_000));
}

/// Each target for 10⁶ inputs (the figures in docs/reliability.md).
#[test]
#[ignore = "a long run: 10^6 inputs a target"]
fn fuzz_a_million_inputs_a_target() {
    run_all(inputs(1_000_000));
}

/// Every finding kept in tests/data/fuzz/ stays fixed. A folder that is
/// missing, or holds no finding of a known target, fails: a replay that
/// replays nothing checks nothing.
#[test]
fn fuzz_findings_stay_fixed() {
    let entries = std::fs::read_dir(findings_dir())
        .unwrap_or_else(|e| panic!("{}: {e}", findings_dir().display()));
    let mut checked = 0;
    for e in entries.flatten() {
        let p = e.path();
        let name = p.file_name().unwrap().to_string_lossy().into_owned();
        let Some((target, _)) = name.split_once('-') else {
            continue;
        };
        let Some((_, (f, _), _, _, _)) = targets().into_iter().find(|t| t.0 == target) else {
            continue;
        };
        let input = std::fs::read(&p).unwrap();
        let r = catch_unwind(AssertUnwindSafe(|| f(&input)));
        assert!(
            matches!(r, Ok(Ok(_))),
            "{}: {:?}",
            p.display(),
            r.map_err(|_| "panic")
        );
        checked += 1;
    }
    println!("{checked} findings replayed");
    assert!(
        checked > 0,
        "no finding replayed from {}",
        findings_dir().display()
    );
}
