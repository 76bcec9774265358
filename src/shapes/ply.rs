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

/// Reads a PLY file into a mesh's input (alpha 1).
pub fn read(path: &Path) -> Result<MeshInput, String> {
    let f = std::fs::File::open(path).map_err(|e| e.to_string())?;
    let mut r = std::io::BufReader::new(f);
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
