//! PLY files for `plymesh`, through ply-rs-bw: ascii and binary, positions,
//! normals and uvs when present, triangles and quads (split in two).

use std::path::Path;

use glam::{Vec2, Vec3};
use ply_rs_bw::parser::Parser;
use ply_rs_bw::ply::{DefaultElement, Property};

use super::MeshInput;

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

/// Checks what the header promises against the bytes that follow it, before
/// the parser allocates for it: each element's count times the fewest bytes
/// one element can take (its fixed-size properties, or two characters a
/// property in ASCII) must fit in the file. An error names the element.
fn check_header(bytes: &[u8]) -> Result<(), String> {
    let end = bytes
        .windows(10)
        .take(MAX_HEADER)
        .position(|w| w == b"end_header")
        .ok_or("not a PLY file: no end_header in its first 1 MiB")?;
    // the header ends with its line
    let end = end
        + bytes[end..]
            .iter()
            .position(|&b| b == b'\n')
            .map_or(10, |k| k + 1);
    let header = std::str::from_utf8(&bytes[..end])
        .map_err(|_| "not a PLY file: its header is not text".to_string())?;
    let body = (bytes.len() - end) as u128;
    let ascii = header.contains("format ascii");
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
    let has_end = |b: &[u8]| {
        b.windows(10)
            .any(|w| w == b"end_header")
            .then_some(())
            .ok_or_else(|| "not a PLY file: no end_header in its first 1 MiB".to_string())
    };
    let bytes = crate::input::read_bytes(path, MAX_HEADER, has_end).map_err(|e| e.to_string())?;
    parse(&bytes)
}

/// Reads a PLY point cloud: each vertex's `x y z`, `nx ny nz` (required)
/// and `radius` (if every vertex has one), within the same limits as
/// [`read`].
pub fn read_points(path: &Path) -> Result<(Vec<Vec3>, Vec<Vec3>, Option<Vec<f32>>), String> {
    let has_end = |b: &[u8]| {
        b.windows(10)
            .any(|w| w == b"end_header")
            .then_some(())
            .ok_or_else(|| "not a PLY file: no end_header in its first 1 MiB".to_string())
    };
    let bytes = crate::input::read_bytes(path, MAX_HEADER, has_end).map_err(|e| e.to_string())?;
    check_header(&bytes)?;
    let mut r = std::io::Cursor::new(&bytes[..]);
    let ply = Parser::<DefaultElement>::new()
        .read_ply(&mut r)
        .map_err(|e| format!("not a readable PLY file: {e}"))?;
    let verts = ply.payload.get("vertex").ok_or("no \"vertex\" element")?;
    let mut p = Vec::with_capacity(verts.len());
    let mut n = Vec::with_capacity(verts.len());
    let mut radius = Vec::new();
    for (i, v) in verts.iter().enumerate() {
        let (Some(x), Some(y), Some(z)) = (get(v, &["x"]), get(v, &["y"]), get(v, &["z"])) else {
            return Err(format!("vertex {i} has no x, y, z"));
        };
        let (Some(a), Some(b), Some(c)) = (get(v, &["nx"]), get(v, &["ny"]), get(v, &["nz"])) else {
            return Err(format!("vertex {i} has no nx, ny, nz (a surfel needs its normal)"));
        };
        p.push(Vec3::new(x, y, z));
        n.push(Vec3::new(a, b, c));
        if let Some(r) = get(v, &["radius"]) {
            radius.push(r);
        }
    }
    let radius = (radius.len() == p.len() && !p.is_empty()).then_some(radius);
    Ok((p, n, radius))
}

/// A PLY file's bytes into a mesh's input (alpha 1): its header checked
/// against its size before the parser allocates for it.
pub fn parse(bytes: &[u8]) -> Result<MeshInput, String> {
    check_header(bytes)?;
    let mut r = std::io::Cursor::new(bytes);
    let ply = Parser::<DefaultElement>::new()
        .read_ply(&mut r)
        .map_err(|e| format!("not a readable PLY file: {e}"))?;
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
