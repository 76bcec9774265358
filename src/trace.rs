//! The `ulpray trace` contract: rays in as CSV, hits out as CSV.
//!
//! In: a header `ox,oy,oz,dx,dy,dz` with an optional seventh column `tmax`;
//! lines starting with `#` (and blank lines) are skipped; each number is read
//! as the nearest `f32`; `tmax` defaults to `+inf` and must be positive.
//!
//! Out: the header [`OUT_HEADER`], one row per ray in input order: `ray` is the
//! 0-based row index, `hit` 1 or 0, and on a miss every later field is empty.
//! A method that cannot answer a ray (Embree, for a ray beyond its range)
//! leaves `hit` empty too ([`format_unavailable`]).
//! Floats are printed in the shortest form that reads back to the same `f32`
//! (a negative zero as `0`).

use std::fmt::Write;

use glam::Vec3;

use crate::geometry::Ray;
use crate::interaction::Hit;

/// The header of the output.
pub const OUT_HEADER: &str = "ray,hit,t,px,py,pz,nx,ny,nz,u,v,shape,prim";

/// A rays file that cannot be used, with its 1-based line number.
#[derive(Clone, Debug, PartialEq)]
pub struct RaysError {
    /// 1-based line number.
    pub line: usize,
    /// What is wrong.
    pub msg: String,
}

impl std::fmt::Display for RaysError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "line {}: {}", self.line, self.msg)
    }
}

impl std::error::Error for RaysError {}

/// Reads a rays file. Errors name the line: a wrong header, a wrong number
/// of fields, a malformed number, a NaN or infinite origin or direction, a
/// zero direction, a `tmax` that is not positive (NaN, 0, −1, −inf alike).
pub fn read_rays(text: &str) -> Result<Vec<Ray>, RaysError> {
    Ok(read_rays_numbered(text)?
        .into_iter()
        .map(|(_, r)| r)
        .collect())
}

/// The rays file at `path` ([`read_rays_numbered`]), read within the input
/// bounds ([`crate::input::read_text`]); an error names the file, and the
/// line (and column) where it stops being readable text or a valid row.
///
/// # Errors
/// A file that cannot be read, is not text, or has a malformed row.
pub fn read_rays_file(path: &std::path::Path) -> Result<Vec<(usize, Ray)>, String> {
    let text = crate::input::read_text(path).map_err(|e| match e.line {
        Some(_) => format!("{}:{e}", path.display()),
        None => format!("cannot read rays '{}': {e}", path.display()),
    })?;
    read_rays_numbered(&text).map_err(|e| format!("{}: {e}", path.display()))
}

/// [`read_rays`], each ray with its 1-based line number (for messages about
/// one ray).
pub fn read_rays_numbered(text: &str) -> Result<Vec<(usize, Ray)>, RaysError> {
    // lone CR line endings and a byte-order mark, as every text reader takes them
    let owned;
    let text = if text.contains('\r') || text.starts_with('\u{feff}') {
        owned = crate::input::normalize(text.to_string());
        owned.as_str()
    } else {
        text
    };
    let err = |line: usize, msg: String| RaysError { line, msg };
    let mut lines = text
        .lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.trim()))
        .filter(|(_, l)| !l.is_empty() && !l.starts_with('#'));
    let Some((hline, header)) = lines.next() else {
        return Err(err(
            1,
            "empty rays file: expected the header ox,oy,oz,dx,dy,dz[,tmax]".into(),
        ));
    };
    let cols: Vec<&str> = header.split(',').map(str::trim).collect();
    let with_tmax = match cols.as_slice() {
        ["ox", "oy", "oz", "dx", "dy", "dz"] => false,
        ["ox", "oy", "oz", "dx", "dy", "dz", "tmax"] => true,
        _ => {
            return Err(err(
                hline,
                format!(
                "expected the header ox,oy,oz,dx,dy,dz or ox,oy,oz,dx,dy,dz,tmax, found '{header}'"
            ),
            ))
        }
    };
    let n = if with_tmax { 7 } else { 6 };
    let mut rays = Vec::new();
    for (line, l) in lines {
        let fields: Vec<&str> = l.split(',').map(str::trim).collect();
        if fields.len() != n {
            return Err(err(
                line,
                format!("expected {n} fields, found {}", fields.len()),
            ));
        }
        let mut v = [0f32; 7];
        for (k, f) in fields.iter().enumerate() {
            v[k] = f
                .parse::<f32>()
                .map_err(|_| err(line, format!("field {} '{f}' is not a number", k + 1)))?;
        }
        let o = Vec3::new(v[0], v[1], v[2]);
        let d = Vec3::new(v[3], v[4], v[5]);
        if !o.is_finite() {
            return Err(err(line, format!("the origin {o} is not finite")));
        }
        if !d.is_finite() {
            return Err(err(line, format!("the direction {d} is not finite")));
        }
        if d == Vec3::ZERO {
            return Err(err(line, "the direction is zero".into()));
        }
        let tmax = if with_tmax { v[6] } else { f32::INFINITY };
        // one rule: a ray hits in (0, tmax], so tmax must be positive
        if !(tmax > 0.0) {
            return Err(err(
                line,
                format!(
                    "tmax {tmax} is not positive (a ray hits at 0 < t <= tmax; +inf for no limit)"
                ),
            ));
        }
        rays.push((line, Ray::with_tmax(o, d, tmax)));
    }
    Ok(rays)
}

/// Rays as a rays file, after a `# comment` line: the header with `tmax`,
/// then a row a ray, each number in the shortest form that reads back to
/// the same `f32` (a zero's sign kept), so that [`read_rays`] gives the same
/// rays bit for bit. The one writer of the format (`diff -o`, `report
/// --export`).
#[must_use]
pub fn write_rays<'a>(comment: &str, rays: impl IntoIterator<Item = &'a Ray>) -> String {
    let mut s = format!("# {comment}\nox,oy,oz,dx,dy,dz,tmax\n");
    for r in rays {
        let _ = writeln!(
            s,
            "{},{},{},{},{},{},{}",
            r.o.x, r.o.y, r.o.z, r.d.x, r.d.y, r.d.z, r.tmax
        );
    }
    s
}

/// The row of ray `index` for a method that could not answer it (Embree, for
/// a ray outside its range): the `hit` field and every later one empty.
#[must_use]
pub fn format_unavailable(index: usize) -> String {
    format!("{index}{}", ",".repeat(OUT_HEADER.split(',').count() - 1))
}

/// Whether `row` is a row [`format_row`] or [`format_unavailable`] writes:
/// the ray's index, then a miss (`0` and every later field empty), a hit
/// (`1`, ten numbers and two whole numbers) or nothing answered (every
/// field empty). `None` when it is; else what is wrong with it.
#[must_use]
pub fn check_row(row: &str) -> Option<String> {
    let f: Vec<&str> = row.split(',').collect();
    let want = OUT_HEADER.split(',').count();
    if f.len() != want {
        return Some(format!("{} fields where the header has {want}", f.len()));
    }
    if f[0].parse::<usize>().is_err() {
        return Some(format!("ray '{}' is not an index", f[0]));
    }
    let rest_empty = f[2..].iter().all(|x| x.is_empty());
    match f[1] {
        "0" | "" if rest_empty => None,
        "0" | "" => Some("a row that is not a hit has values after its hit field".into()),
        "1" => {
            let names: Vec<&str> = OUT_HEADER.split(',').collect();
            for (k, x) in f.iter().enumerate().take(11).skip(2) {
                if x.parse::<f32>().is_err() {
                    return Some(format!("{} '{x}' of a hit is not a number", names[k]));
                }
            }
            for (k, x) in f.iter().enumerate().skip(11) {
                if x.parse::<u64>().is_err() {
                    return Some(format!("{} '{x}' of a hit is not a whole number", names[k]));
                }
            }
            None
        }
        h => Some(format!("hit '{h}' is not 0 or 1")),
    }
}

/// One output row for ray `index`: `hit` is the hit and the primitive's index
/// inside its shape.
#[must_use]
pub fn format_row(index: usize, hit: Option<(&Hit, u32)>) -> String {
    let mut s = String::new();
    match hit {
        None => {
            let _ = write!(s, "{index},0,,,,,,,,,,,");
        }
        Some((h, prim)) => {
            // −0 is printed as 0: the same number, and what readers expect
            let z = |x: f32| x + 0.0;
            let (p, n) = (h.dg.p, h.dg.n);
            let _ = write!(
                s,
                "{index},1,{},{},{},{},{},{},{},{},{},{},{}",
                z(h.t),
                z(p.x),
                z(p.y),
                z(p.z),
                z(n.x),
                z(n.y),
                z(n.z),
                z(h.dg.u),
                z(h.dg.v),
                h.dg.shape,
                prim
            );
        }
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    /// What [`write_rays`] writes, [`read_rays`] reads back bit for bit:
    /// signed zeros, subnormals, the largest `f32`, an infinite `tmax`.
    #[test]
    fn written_rays_read_back_bit_for_bit() {
        let rays = [
            Ray::with_tmax(
                Vec3::new(-0.0, 1e-45, 3.4028235e38),
                Vec3::new(0.1, -0.0, 1.0),
                f32::INFINITY,
            ),
            Ray::with_tmax(
                Vec3::new(1.0 / 3.0, -2.5e-38, 7.0),
                Vec3::new(-1e-30, 2.0, -0.3),
                0.75,
            ),
        ];
        let text = write_rays("two rays", &rays);
        assert!(
            text.starts_with("# two rays\nox,oy,oz,dx,dy,dz,tmax\n"),
            "{text}"
        );
        let back = read_rays(&text).unwrap();
        assert_eq!(back.len(), 2);
        for (a, b) in rays.iter().zip(&back) {
            let bits =
                |r: &Ray| [r.o.x, r.o.y, r.o.z, r.d.x, r.d.y, r.d.z, r.tmax].map(f32::to_bits);
            assert_eq!(bits(a), bits(b), "{text}");
        }
    }

    #[test]
    fn reads_rays_with_and_without_tmax() {
        let r = read_rays("ox,oy,oz,dx,dy,dz\n# c\n0,0,-5,0,0,1\n\n0.1,0,0,1,0,0\n").unwrap();
        assert_eq!(r.len(), 2);
        assert_eq!(r[0].tmax, f32::INFINITY);
        let r = read_rays("ox,oy,oz,dx,dy,dz,tmax\n0,0,-5,0,0,1,3.5\n").unwrap();
        assert_eq!(r[0].tmax, 3.5);
        // the nearest f32, not a double rounding through f64
        let r = read_rays("ox,oy,oz,dx,dy,dz\n0.1,0,0,1,0,0\n").unwrap();
        assert_eq!(r[0].o.x, 0.1f32);
    }

    #[test]
    fn errors_name_the_line() {
        let e = read_rays("ox,oy,oz,dx,dy,dz\n0,0,0,1,0,0\n0,0,nan,1,0,0\n").unwrap_err();
        assert_eq!(e.line, 3);
        assert_eq!(
            read_rays("ox,oy,oz,dx,dy,dz\n0,0,0,0,0,0\n")
                .unwrap_err()
                .line,
            2
        );
        assert_eq!(
            read_rays("ox,oy,oz,dx,dy,dz\n0,0,0,1,0\n")
                .unwrap_err()
                .line,
            2
        );
        assert_eq!(
            read_rays("ox,oy,oz,dx,dy,dz\n0,0,x,1,0,0\n")
                .unwrap_err()
                .line,
            2
        );
        assert_eq!(read_rays("a,b\n").unwrap_err().line, 1);
        assert_eq!(
            read_rays("ox,oy,oz,dx,dy,dz\n1e39,0,0,1,0,0\n")
                .unwrap_err()
                .line,
            2
        );
    }

    #[test]
    fn miss_rows_are_empty_after_hit() {
        assert_eq!(format_row(3, None), "3,0,,,,,,,,,,,");
        assert_eq!(
            format_row(3, None).split(',').count(),
            OUT_HEADER.split(',').count()
        );
    }
}
