//! PLY files for `plymesh`, through ply-rs-bw: ascii and binary, positions,
//! normals and uvs when present, triangles and quads (split in two).

use std::path::Path;

use glam::{Vec2, Vec3};
use ply_rs_bw::parser::Parser;
use ply_rs_bw::ply::{DefaultElement, Property};

use super::{CloudInput, MeshInput};

fn scalar(p: &Property) -> Option<f64> {
    Some(match *p {
        Property::Char(x) => x as f64,
        Property::UChar(x) => x as f64,
        Property::Short(x) => x as f64,
        Property::UShort(x) => x as f64,
        Property::Int(x) => x as f64,
        Property::UInt(x) => x as f64,
        Property::Float(x) => x as f64,
        Property::Double(x) => x,
        _ => return None,
    })
}

fn list(p: &Property) -> Option<Vec<i64>> {
    Some(match p {
        Property::ListChar(v) => v.iter().map(|&x| x as i64).collect(),
        Property::ListUChar(v) => v.iter().map(|&x| x as i64).collect(),
        Property::ListShort(v) => v.iter().map(|&x| x as i64).collect(),
        Property::ListUShort(v) => v.iter().map(|&x| x as i64).collect(),
        Property::ListInt(v) => v.iter().map(|&x| x as i64).collect(),
        Property::ListUInt(v) => v.iter().map(|&x| x as i64).collect(),
        _ => return None,
    })
}

fn get(e: &DefaultElement, names: &[&str]) -> Option<f32> {
    names
        .iter()
        .find_map(|n| e.get(*n).and_then(scalar))
        .map(|x| x as f32)
}

/// The longest PLY header read (1 MiB): the header is text up to
/// `end_header`, and a file without one is not a PLY file.
const MAX_HEADER: usize = 1 << 20;

/// A PLY header read line by line, by keyword: `end` is the offset of the
/// first byte after its `end_header` line, `text` the header, `format` the
/// second word of its `format` line. A comment that holds `end_header` or
/// `format binary_little_endian 1.0` is a comment: only a line whose first
/// word is the keyword counts.
struct Header<'a> {
    end: usize,
    text: &'a str,
    format: &'a str,
}

/// [`Header`] of `bytes`, read within its first [`MAX_HEADER`] bytes.
fn header(bytes: &[u8]) -> Result<Header<'_>, String> {
    let head = &bytes[..bytes.len().min(MAX_HEADER)];
    let mut at = 0;
    let mut format = None;
    for (k, line) in head.split_inclusive(|&b| b == b'\n').enumerate() {
        let next = at + line.len();
        let text = std::str::from_utf8(line)
            .map_err(|_| "not a PLY file: its header is not text".to_string())?;
        let mut words = text.split_whitespace();
        let first = words.next();
        if k == 0 && first != Some("ply") {
            return Err("not a PLY file: its first line is not \"ply\"".into());
        }
        match first {
            Some("format") if format.is_none() => format = words.next(),
            Some("end_header") if line.ends_with(b"\n") || next == bytes.len() => {
                let text = std::str::from_utf8(&bytes[..next])
                    .map_err(|_| "not a PLY file: its header is not text".to_string())?;
                let format = format.ok_or("not a PLY file: its header has no format line")?;
                return Ok(Header {
                    end: next,
                    text,
                    format,
                });
            }
            _ => {}
        }
        at = next;
    }
    Err("not a PLY file: no end_header line in its first 1 MiB".into())
}

/// Checks what the header promises against the bytes that follow it, before
/// the parser allocates for it: each element's count times the fewest bytes
/// one element can take (its fixed-size properties, or two characters a
/// property in ASCII) must fit in the file. An error names the element.
fn check_header(bytes: &[u8]) -> Result<(), String> {
    let h = header(bytes)?;
    let (end, header) = (h.end, h.text);
    let body = (bytes.len() - end) as u128;
    let ascii = h.format == "ascii";
    let size = |ty: &str| -> u128 {
        match ty {
            "char" | "uchar" | "int8" | "uint8" => 1,
            "short" | "ushort" | "int16" | "uint16" => 2,
            "double" | "float64" => 8,
            _ => 4,
        }
    };
    let mut elements: Vec<(String, u128, u128)> = Vec::new();
    for line in header.lines() {
        let w: Vec<&str> = line.split_whitespace().collect();
        match w.as_slice() {
            ["element", name, count] => {
                let n = count
                    .parse::<u128>()
                    .map_err(|_| format!("element \"{name}\": count '{count}' is not a number"))?;
                elements.push((name.to_string(), n, 0));
            }
            ["property", "list", count_ty, ..] => {
                if let Some(e) = elements.last_mut() {
                    e.2 += if ascii { 2 } else { size(count_ty) };
                }
            }
            ["property", ty, _] => {
                if let Some(e) = elements.last_mut() {
                    e.2 += if ascii { 2 } else { size(ty) };
                }
            }
            _ => {}
        }
    }
    let mut need = 0u128;
    for (name, n, each) in &elements {
        need += n * each.max(&1);
        if need > body {
            return Err(format!(
                "the header promises {n} \"{name}\" elements, more than the {body} bytes after it can hold"
            ));
        }
    }
    Ok(())
}

/// Reads a PLY file into a mesh's input (alpha 1): at most
/// [`crate::input::MAX_FILE_BYTES`], its header checked against its size.
pub fn read(path: &Path) -> Result<MeshInput, String> {
    parse(&read_file(path)?)
}

/// A PLY file's bytes, at most [`crate::input::MAX_FILE_BYTES`], refused
/// early when its first MiB has no `end_header`.
fn read_file(path: &Path) -> Result<Vec<u8>, String> {
    let has_end = |b: &[u8]| {
        b.windows(10)
            .any(|w| w == b"end_header")
            .then_some(())
            .ok_or_else(|| "not a PLY file: no end_header in its first 1 MiB".to_string())
    };
    crate::input::read_bytes(path, MAX_HEADER, has_end).map_err(|e| e.to_string())
}

/// Reads a PLY point cloud: each vertex's `x y z`, `nx ny nz` (required)
/// and `radius` (if every vertex has one), within the same limits as
/// [`read`].
pub fn read_points(path: &Path) -> Result<CloudInput, String> {
    parse_points(&read_file(path)?)
}

/// A PLY point cloud's bytes (see [`read_points`]): binary files of float
/// vertex properties straight into the arrays, any other through the
/// generic parser.
pub fn parse_points(bytes: &[u8]) -> Result<CloudInput, String> {
    check_header(bytes)?;
    if let Some(cloud) = binary_points(bytes)? {
        return Ok(cloud);
    }
    generic_points(bytes)
}

/// The generic parser's elements of a PLY file.
fn elements(bytes: &[u8]) -> Result<ply_rs_bw::ply::Ply<DefaultElement>, String> {
    let mut r = std::io::Cursor::new(bytes);
    Parser::<DefaultElement>::new()
        .read_ply(&mut r)
        .map_err(|e| format!("not a readable PLY file: {e}"))
}

fn generic_points(bytes: &[u8]) -> Result<CloudInput, String> {
    let ply = elements(bytes)?;
    let verts = ply.payload.get("vertex").ok_or("no \"vertex\" element")?;
    let mut p = Vec::with_capacity(verts.len());
    let mut n = Vec::with_capacity(verts.len());
    let mut radius = Vec::new();
    for (i, v) in verts.iter().enumerate() {
        let (Some(x), Some(y), Some(z)) = (get(v, &["x"]), get(v, &["y"]), get(v, &["z"])) else {
            return Err(format!("vertex {i} has no x, y, z"));
        };
        let (Some(a), Some(b), Some(c)) = (get(v, &["nx"]), get(v, &["ny"]), get(v, &["nz"]))
        else {
            return Err(format!(
                "vertex {i} has no nx, ny, nz (a surfel needs its normal)"
            ));
        };
        p.push(Vec3::new(x, y, z));
        n.push(Vec3::new(a, b, c));
        if let Some(r) = get(v, &["radius"]) {
            radius.push(r);
        }
    }
    let radius = (radius.len() == p.len() && !p.is_empty()).then_some(radius);
    Ok(CloudInput { p, n, radius })
}

/// The points of a binary PLY file whose first element is `vertex` with
/// scalar properties only, read straight into the arrays (the generic
/// parser keeps a map of named properties per vertex, hundreds of bytes a
/// point, which tens of millions of points do not fit in); `None` for any
/// other layout, which the generic parser reads.
fn binary_points(bytes: &[u8]) -> Result<Option<CloudInput>, String> {
    let Ok(h) = header(bytes) else {
        return Ok(None);
    };
    let little = match h.format {
        "binary_little_endian" => true,
        "binary_big_endian" => false,
        _ => return Ok(None),
    };
    let (end, header) = (h.end, h.text);
    let mut count = None;
    let mut props: Vec<(String, usize)> = Vec::new();
    for line in header.lines() {
        let w: Vec<&str> = line.split_whitespace().collect();
        match (w.as_slice(), count) {
            (["element", "vertex", n], None) => count = n.parse::<usize>().ok(),
            (["element", ..], None) => return Ok(None),
            (["element", ..], Some(_)) => break,
            (["property", "list", ..], Some(_)) => return Ok(None),
            (["property", ty, name], Some(_)) => {
                let size = match *ty {
                    "char" | "uchar" | "int8" | "uint8" => 1,
                    "short" | "ushort" | "int16" | "uint16" => 2,
                    "int" | "uint" | "int32" | "uint32" | "float" | "float32" => 4,
                    "double" | "float64" => 8,
                    _ => return Ok(None),
                };
                // only float and double properties are read here
                if !matches!(*ty, "float" | "float32" | "double" | "float64") {
                    return Ok(None);
                }
                props.push((name.to_string(), size));
            }
            _ => {}
        }
    }
    let Some(n) = count else { return Ok(None) };
    let stride: usize = props.iter().map(|p| p.1).sum();
    let at = |name: &str| {
        props.iter().position(|p| p.0 == name).map(|i| {
            let off: usize = props[..i].iter().map(|p| p.1).sum();
            (off, props[i].1)
        })
    };
    let body = &bytes[end..];
    if body.len() < n.saturating_mul(stride) {
        return Err(format!(
            "the header promises {n} vertices of {stride} bytes, more than the {} bytes after it",
            body.len()
        ));
    }
    let read = |v: &[u8], (off, size): (usize, usize)| -> f32 {
        let b = &v[off..off + size];
        if size == 8 {
            let a: [u8; 8] = std::array::from_fn(|k| b[k]);
            (if little {
                f64::from_le_bytes(a)
            } else {
                f64::from_be_bytes(a)
            }) as f32
        } else {
            let a: [u8; 4] = std::array::from_fn(|k| b[k]);
            if little {
                f32::from_le_bytes(a)
            } else {
                f32::from_be_bytes(a)
            }
        }
    };
    let need = |name: &str| at(name).ok_or_else(|| format!("the vertices have no \"{name}\""));
    let (x, y, z) = (need("x")?, need("y")?, need("z")?);
    let (nx, ny, nz) = (
        need("nx").map_err(|e| format!("{e} (a surfel needs its normal)"))?,
        need("ny")?,
        need("nz")?,
    );
    let radius = at("radius");
    let mut p = Vec::with_capacity(n);
    let mut nrm = Vec::with_capacity(n);
    let mut r = radius.map(|_| Vec::with_capacity(n));
    for v in body.chunks_exact(stride.max(1)).take(n) {
        p.push(Vec3::new(read(v, x), read(v, y), read(v, z)));
        nrm.push(Vec3::new(read(v, nx), read(v, ny), read(v, nz)));
        if let (Some(r), Some(k)) = (r.as_mut(), radius) {
            r.push(read(v, k));
        }
    }
    Ok(Some(CloudInput {
        p,
        n: nrm,
        radius: r,
    }))
}

/// A PLY file's bytes into a mesh's input (alpha 1): its header checked
/// against its size before the parser allocates for it.
pub fn parse(bytes: &[u8]) -> Result<MeshInput, String> {
    check_header(bytes)?;
    let ply = elements(bytes)?;
    let verts = ply.payload.get("vertex").ok_or("no \"vertex\" element")?;
    let mut p = Vec::with_capacity(verts.len());
    let (mut n, mut uv) = (Vec::new(), Vec::new());
    for (i, v) in verts.iter().enumerate() {
        let (Some(x), Some(y), Some(z)) = (get(v, &["x"]), get(v, &["y"]), get(v, &["z"])) else {
            return Err(format!("vertex {i} has no x, y, z"));
        };
        p.push(Vec3::new(x, y, z));
        if let (Some(a), Some(b), Some(c)) = (get(v, &["nx"]), get(v, &["ny"]), get(v, &["nz"])) {
            n.push(Vec3::new(a, b, c));
        }
        let u = get(v, &["u", "s", "texture_u", "texture_s"]);
        let w = get(v, &["v", "t", "texture_v", "texture_t"]);
        if let (Some(u), Some(w)) = (u, w) {
            uv.push(Vec2::new(u, w));
        }
    }
    let mut indices = Vec::new();
    if let Some(faces) = ply.payload.get("face") {
        for (i, f) in faces.iter().enumerate() {
            let idx = ["vertex_indices", "vertex_index"]
                .iter()
                .find_map(|k| f.get(*k).and_then(list))
                .ok_or_else(|| format!("face {i} has no vertex_indices"))?;
            match idx.len() {
                3 => indices.extend_from_slice(&idx),
                4 => indices.extend_from_slice(&[idx[0], idx[1], idx[2], idx[0], idx[2], idx[3]]),
                k => {
                    return Err(format!(
                        "face {i} has {k} vertices (triangles and quads are read)"
                    ))
                }
            }
        }
    }
    let (nfull, uvfull) = (
        n.len() == p.len() && !n.is_empty(),
        uv.len() == p.len() && !uv.is_empty(),
    );
    Ok(MeshInput {
        indices,
        n: nfull.then_some(n),
        uv: uvfull.then_some(uv),
        p,
        s: None,
        face_indices: None,
        alpha: 1.0,
        shadow_alpha: 1.0,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The binary fast path reads what the generic parser reads, little and
    /// big endian, floats and doubles; a short body is an error.
    #[test]
    fn binary_points_match_the_generic_parser() {
        let pts: [[f64; 7]; 3] = [
            [0.5, -1.25, 3.0, 0.0, 0.0, 1.0, 0.125],
            [1e-3, 2.5, -7.75, 0.6, 0.8, 0.0, 0.25],
            [-2.0, 0.0, 1e6, 1.0, 0.0, 0.0, 0.5],
        ];
        for (format, double) in [
            ("binary_little_endian", false),
            ("binary_big_endian", false),
            ("binary_little_endian", true),
        ] {
            let ty = if double { "double" } else { "float" };
            let mut b = format!("ply\nformat {format} 1.0\nelement vertex 3\n").into_bytes();
            for name in ["x", "y", "z", "nx", "ny", "nz", "radius"] {
                b.extend(format!("property {ty} {name}\n").bytes());
            }
            b.extend(b"end_header\n");
            for v in &pts {
                for &x in v {
                    match (double, format == "binary_big_endian") {
                        (true, _) => b.extend(x.to_le_bytes()),
                        (false, false) => b.extend((x as f32).to_le_bytes()),
                        (false, true) => b.extend((x as f32).to_be_bytes()),
                    }
                }
            }
            let fast = binary_points(&b).unwrap().expect("the fast path takes it");
            let generic = generic_points(&b).unwrap();
            assert_eq!(fast, generic, "{format} {ty}");
            assert_eq!(fast.p[2], Vec3::new(-2.0, 0.0, 1e6));
            assert_eq!(fast.radius.as_deref(), Some(&[0.125f32, 0.25, 0.5][..]));
            assert!(binary_points(&b[..b.len() - 1]).is_err());
        }
    }

    /// The header is read line by line, by keyword: an ASCII file whose
    /// comment holds `format binary_little_endian 1.0` is ASCII (it was read
    /// as binary), and a binary file whose comment holds `end_header` has
    /// its body after its real `end_header` line (it was misparsed). Each
    /// reads as the same file without the comment does.
    #[test]
    fn the_header_is_read_by_keyword() {
        let ascii = |comment: &str| {
            format!(
                "ply\nformat ascii 1.0\n{comment}element vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n"
            )
            .into_bytes()
        };
        let plain = parse(&ascii("")).unwrap();
        let tricked = parse(&ascii("comment format binary_little_endian 1.0\n")).unwrap();
        assert_eq!(plain.p, tricked.p);
        assert_eq!(plain.indices, tricked.indices);
        // the points' binary fast path does not take an ASCII file
        assert!(
            binary_points(&ascii("comment format binary_little_endian 1.0\n"))
                .unwrap()
                .is_none()
        );
        let binary = |comment: &str| {
            let mut b = format!(
                "ply\nformat binary_little_endian 1.0\n{comment}element vertex 3\nproperty float x\nproperty float y\nproperty float z\nproperty float nx\nproperty float ny\nproperty float nz\nend_header\n"
            )
            .into_bytes();
            for v in [
                [0.0f32, 0.0, 0.0, 0.0, 0.0, 1.0],
                [1.0, 0.0, 0.0, 0.0, 0.0, 1.0],
                [0.0, 2.0, 0.0, 0.0, 0.0, 1.0],
            ] {
                for x in v {
                    b.extend(x.to_le_bytes());
                }
            }
            b
        };
        let plain = binary_points(&binary("")).unwrap().expect("the fast path");
        let tricked = binary_points(&binary("comment end_header\n"))
            .unwrap()
            .expect("the fast path");
        assert_eq!(plain, tricked);
        assert_eq!(tricked.p[2], Vec3::new(0.0, 2.0, 0.0));
        assert_eq!(
            generic_points(&binary("comment end_header\n")).unwrap(),
            plain
        );
        // not a PLY file, and a header with no end
        assert!(header(b"ply?\nformat ascii 1.0\nend_header\n").is_err());
        assert!(header(b"ply\nformat ascii 1.0\ncomment end_header\n").is_err());
    }
}
