//! Parameter lists (`"type name" value` or `"type name" [ values ]`), and
//! the positions and errors of the scene files they come from.
//!
//! A leaf module: the scene parser reads parameter lists, and each shape builds
//! itself from one, so both depend on it and neither on the other.

use std::cell::Cell;
use std::fmt;

use glam::Vec3;

/// A position in a scene file: the file's index in [`crate::scene::Scene::files`], 1-based
/// line and column.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub struct Loc {
    /// Index into the list of files read.
    pub file: usize,
    /// 1-based line.
    pub line: u32,
    /// 1-based column (in characters).
    pub col: u32,
}

/// A scene that cannot be read: a message with `file:line:column` when it
/// has a position.
#[derive(Clone, Debug, PartialEq)]
pub struct SceneError {
    /// The file's path, once known.
    pub path: Option<String>,
    /// Where, if anywhere.
    pub loc: Option<Loc>,
    /// What is wrong.
    pub msg: String,
}

impl SceneError {
    /// An error at a position.
    pub fn at(loc: Loc, msg: impl Into<String>) -> SceneError {
        SceneError {
            path: None,
            loc: Some(loc),
            msg: msg.into(),
        }
    }

    /// An error with no position (a file that cannot be opened).
    pub fn plain(msg: impl Into<String>) -> SceneError {
        SceneError {
            path: None,
            loc: None,
            msg: msg.into(),
        }
    }
}

impl fmt::Display for SceneError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match (self.loc, &self.path) {
            (Some(l), Some(p)) => write!(f, "{p}:{}:{}: {}", l.line, l.col, self.msg),
            (Some(l), None) => write!(f, "{}:{}: {}", l.line, l.col, self.msg),
            _ => f.write_str(&self.msg),
        }
    }
}

impl std::error::Error for SceneError {}

/// A number as written in a scene file, kept as text (so that it is parsed
/// once, to the precision it is used at), stored without a heap allocation
/// when it is short, as nearly every number is: 24 bytes, where a `String`
/// is 24 bytes and an allocation.
#[derive(Clone, PartialEq, Eq)]
pub enum NumText {
    /// Up to 22 bytes in place.
    Short {
        /// How many of `bytes` are the text.
        len: u8,
        /// The text, ASCII.
        bytes: [u8; 22],
    },
    /// Longer text.
    Long(Box<str>),
}

impl NumText {
    /// The number `s` as written.
    #[must_use]
    pub fn new(s: &str) -> NumText {
        if s.len() <= 22 {
            let mut bytes = [0u8; 22];
            bytes[..s.len()].copy_from_slice(s.as_bytes());
            NumText::Short {
                len: s.len() as u8,
                bytes,
            }
        } else {
            NumText::Long(s.into())
        }
    }

    /// The text.
    #[must_use]
    pub fn as_str(&self) -> &str {
        match self {
            // the bytes came from a &str and are cut where it ended
            NumText::Short { len, bytes } => {
                std::str::from_utf8(&bytes[..*len as usize]).unwrap_or_default()
            }
            NumText::Long(s) => s,
        }
    }
}

impl std::ops::Deref for NumText {
    type Target = str;
    fn deref(&self) -> &str {
        self.as_str()
    }
}

impl fmt::Debug for NumText {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        fmt::Debug::fmt(self.as_str(), f)
    }
}

impl fmt::Display for NumText {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

impl From<&str> for NumText {
    fn from(s: &str) -> NumText {
        NumText::new(s)
    }
}

/// One value of a parameter, as written.
#[derive(Clone, Debug, PartialEq)]
pub enum Value {
    /// A number (kept as text, parsed to the precision it is used at).
    Num(NumText),
    /// A string (also `true` / `false` for bools).
    Str(String),
}

/// One parameter of a directive.
#[derive(Clone, Debug)]
pub struct Param {
    /// The canonical type: integer, float, point2, vector2, point3, vector3,
    /// normal3, bool, string, texture, rgb, spectrum, xyz, blackbody.
    pub ty: &'static str,
    /// The name.
    pub name: String,
    /// The values.
    pub values: Vec<Value>,
    /// Where its declaration string starts.
    pub loc: Loc,
    used: Cell<bool>,
}

/// The parameter types of pbrt-v3, with their aliases.
fn canonical_type(t: &str) -> Option<&'static str> {
    Some(match t {
        "integer" => "integer",
        "float" => "float",
        "point2" => "point2",
        "vector2" => "vector2",
        "point3" | "point" => "point3",
        "vector3" | "vector" => "vector3",
        "normal3" | "normal" => "normal3",
        "bool" => "bool",
        "string" => "string",
        "texture" => "texture",
        "rgb" | "color" => "rgb",
        "spectrum" => "spectrum",
        "xyz" => "xyz",
        "blackbody" => "blackbody",
        _ => return None,
    })
}

impl Param {
    /// Checks a declaration and its values against the type.
    pub fn new(decl: &str, values: Vec<Value>, loc: Loc) -> Result<Param, SceneError> {
        let words: Vec<&str> = decl.split_whitespace().collect();
        if words.len() != 2 {
            return Err(SceneError::at(
                loc,
                format!("malformed parameter declaration \"{decl}\" (expected \"type name\")"),
            ));
        }
        let ty = canonical_type(words[0]).ok_or_else(|| {
            SceneError::at(
                loc,
                format!("unknown parameter type '{}' in \"{decl}\"", words[0]),
            )
        })?;
        let numeric = !matches!(ty, "bool" | "string" | "texture" | "spectrum");
        for v in &values {
            match (v, numeric, ty) {
                (Value::Num(_), true, _) | (Value::Str(_), false, _) => {}
                (Value::Num(_), false, "spectrum") => {}
                (Value::Num(n), false, _) => {
                    return Err(SceneError::at(
                        loc,
                        format!("parameter \"{decl}\" takes {ty} values, found the number {n}"),
                    ))
                }
                (Value::Str(s), true, _) => {
                    return Err(SceneError::at(
                        loc,
                        format!("parameter \"{decl}\" takes numbers, found the string \"{s}\""),
                    ))
                }
            }
        }
        let per = match ty {
            "point2" | "vector2" | "blackbody" => 2,
            "point3" | "vector3" | "normal3" | "rgb" | "xyz" => 3,
            _ => 1,
        };
        if values.is_empty() || !values.len().is_multiple_of(per) {
            return Err(SceneError::at(
                loc,
                format!(
                    "parameter \"{decl}\" has {} values, expected a non-zero multiple of {per}",
                    values.len()
                ),
            ));
        }
        if ty == "bool" {
            for v in &values {
                if !matches!(v, Value::Str(s) if s == "true" || s == "false") {
                    return Err(SceneError::at(
                        loc,
                        format!("parameter \"{decl}\" takes \"true\" or \"false\""),
                    ));
                }
            }
        }
        if ty == "integer" {
            for v in &values {
                if let Value::Num(n) = v {
                    if n.parse::<i64>().is_err() {
                        return Err(SceneError::at(
                            loc,
                            format!("parameter \"{decl}\" takes integers, found {n}"),
                        ));
                    }
                }
            }
        }
        Ok(Param {
            ty,
            name: words[1].to_string(),
            values,
            loc,
            used: Cell::new(false),
        })
    }

    /// `"type name"` as written back for messages.
    #[must_use]
    pub fn decl(&self) -> String {
        format!("{} {}", self.ty, self.name)
    }

    fn floats(&self) -> Result<Vec<f32>, SceneError> {
        self.values
            .iter()
            .map(|v| match v {
                Value::Num(n) => match n.parse::<f32>() {
                    // a finite number past f32's range would silently become inf
                    Ok(x) if x.is_infinite() && !n.to_ascii_lowercase().contains("inf") => {
                        Err(SceneError::at(
                            self.loc,
                            format!(
                                "the number {n} of \"{}\" is out of the range of f32",
                                self.decl()
                            ),
                        ))
                    }
                    Ok(x) => Ok(x),
                    Err(_) => Err(SceneError::at(self.loc, format!("malformed number {n}"))),
                },
                Value::Str(_) => Err(SceneError::at(self.loc, "expected a number")),
            })
            .collect()
    }
}

/// The parameters of one directive; lookups mark what was used, so that the
/// rest can be reported as ignored.
#[derive(Clone, Debug, Default)]
pub struct ParamSet {
    /// The parameters in the order written.
    pub params: Vec<Param>,
}

impl ParamSet {
    fn find(&self, name: &str, types: &[&str]) -> Result<Option<&Param>, SceneError> {
        let Some(p) = self.params.iter().rev().find(|p| p.name == name) else {
            return Ok(None);
        };
        if !types.contains(&p.ty) {
            return Err(SceneError::at(
                p.loc,
                format!(
                    "parameter '{name}' should be {}, not {}",
                    types.join(" or "),
                    p.ty
                ),
            ));
        }
        p.used.set(true);
        Ok(Some(p))
    }

    fn one<'a>(p: &'a Param, what: &str) -> Result<&'a Value, SceneError> {
        if p.values.len() != 1 {
            return Err(SceneError::at(
                p.loc,
                format!(
                    "parameter '{}' takes one {what}, found {}",
                    p.name,
                    p.values.len()
                ),
            ));
        }
        Ok(&p.values[0])
    }

    /// A single float, or `default`.
    pub fn float(&self, name: &str, default: f32) -> Result<f32, SceneError> {
        match self.find(name, &["float"])? {
            None => Ok(default),
            Some(p) => {
                Self::one(p, "float")?;
                Ok(p.floats()?[0])
            }
        }
    }

    /// All values of a float array, if given.
    pub fn floats(&self, name: &str) -> Result<Option<Vec<f32>>, SceneError> {
        self.find(name, &["float"])?.map(Param::floats).transpose()
    }

    /// A single integer, or `default`.
    pub fn int(&self, name: &str, default: i64) -> Result<i64, SceneError> {
        match self.find(name, &["integer"])? {
            None => Ok(default),
            Some(p) => match Self::one(p, "integer")? {
                Value::Num(n) => n
                    .parse()
                    .map_err(|_| SceneError::at(p.loc, format!("malformed integer {n}"))),
                Value::Str(_) => Err(SceneError::at(p.loc, "expected an integer")),
            },
        }
    }

    /// A single string, if given.
    pub fn string(&self, name: &str) -> Result<Option<String>, SceneError> {
        match self.find(name, &["string"])? {
            None => Ok(None),
            Some(p) => match Self::one(p, "string")? {
                Value::Str(s) => Ok(Some(s.clone())),
                Value::Num(_) => Err(SceneError::at(p.loc, "expected a string")),
            },
        }
    }

    /// All values of a string array, if given.
    pub fn strings(&self, name: &str) -> Result<Option<Vec<String>>, SceneError> {
        let Some(p) = self.find(name, &["string"])? else {
            return Ok(None);
        };
        p.values
            .iter()
            .map(|v| match v {
                Value::Str(s) => Ok(s.clone()),
                Value::Num(_) => Err(SceneError::at(p.loc, "expected strings")),
            })
            .collect::<Result<Vec<_>, _>>()
            .map(Some)
    }

    /// A single bool, or `default`.
    pub fn bool(&self, name: &str, default: bool) -> Result<bool, SceneError> {
        match self.find(name, &["bool"])? {
            None => Ok(default),
            Some(p) => Ok(matches!(Self::one(p, "bool")?, Value::Str(s) if s == "true")),
        }
    }

    /// A single point3, or `default`.
    pub fn point3(&self, name: &str, default: Vec3) -> Result<Vec3, SceneError> {
        match self.find(name, &["point3"])? {
            None => Ok(default),
            Some(p) => {
                let f = p.floats()?;
                if f.len() != 3 {
                    return Err(SceneError::at(
                        p.loc,
                        format!("parameter '{name}' takes one point"),
                    ));
                }
                Ok(Vec3::new(f[0], f[1], f[2]))
            }
        }
    }

    /// A colour given as `rgb`/`color`. Spectra in other forms (`spectrum`,
    /// `blackbody`, `xyz`, a `texture`) are not converted: `Ok(Err(ty))` names
    /// the form so the caller can report it and use its default.
    pub fn rgb(&self, name: &str) -> Result<Option<Result<Vec3, &'static str>>, SceneError> {
        match self.find(name, &["rgb", "spectrum", "blackbody", "xyz", "texture"])? {
            None => Ok(None),
            Some(p) if p.ty == "rgb" => {
                let f = p.floats()?;
                if f.len() != 3 {
                    return Err(SceneError::at(
                        p.loc,
                        format!("parameter '{name}' takes one rgb colour"),
                    ));
                }
                Ok(Some(Ok(Vec3::new(f[0], f[1], f[2]))))
            }
            Some(p) => Ok(Some(Err(p.ty))),
        }
    }

    /// All values of an integer array, if given.
    pub fn ints(&self, name: &str) -> Result<Option<Vec<i64>>, SceneError> {
        let Some(p) = self.find(name, &["integer"])? else {
            return Ok(None);
        };
        p.values
            .iter()
            .map(|v| match v {
                Value::Num(n) => n
                    .parse()
                    .map_err(|_| SceneError::at(p.loc, format!("malformed integer {n}"))),
                Value::Str(_) => Err(SceneError::at(p.loc, "expected an integer")),
            })
            .collect::<Result<Vec<_>, _>>()
            .map(Some)
    }

    /// All values of a 3-vector array (points, normals or vectors, by
    /// `types`), if given.
    pub fn vec3s(&self, name: &str, types: &[&str]) -> Result<Option<Vec<Vec3>>, SceneError> {
        let Some(p) = self.find(name, types)? else {
            return Ok(None);
        };
        let f = p.floats()?;
        Ok(Some(
            f.chunks_exact(3)
                .map(|c| Vec3::new(c[0], c[1], c[2]))
                .collect(),
        ))
    }

    /// Per-vertex (u, v) as pbrt-v3 takes them: `uv` as point2 or float
    /// pairs, else `st`.
    pub fn uvs(&self) -> Result<Option<Vec<glam::Vec2>>, SceneError> {
        for name in ["uv", "st"] {
            if let Some(p) = self.find(name, &["point2", "float"])? {
                let f = p.floats()?;
                if f.len() % 2 != 0 {
                    return Err(SceneError::at(
                        p.loc,
                        format!("\"{}\" has an odd number of values", p.decl()),
                    ));
                }
                return Ok(Some(
                    f.chunks_exact(2)
                        .map(|c| glam::Vec2::new(c[0], c[1]))
                        .collect(),
                ));
            }
        }
        Ok(None)
    }

    /// Where the parameter `name` was written, if it was.
    #[must_use]
    pub fn loc_of(&self, name: &str) -> Option<Loc> {
        self.params
            .iter()
            .rev()
            .find(|p| p.name == name)
            .map(|p| p.loc)
    }

    /// Marks a parameter used (for one read outside the typed lookups).
    pub fn mark_used(&self, name: &str) {
        for p in self.params.iter().filter(|p| p.name == name) {
            p.used.set(true);
        }
    }

    /// The parameters no lookup asked for.
    pub fn unused(&self) -> impl Iterator<Item = &Param> {
        self.params.iter().filter(|p| !p.used.get())
    }
}
