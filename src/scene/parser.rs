//! pbrt-v3 directives to a [`Scene`]: the graphics state machine of pbrt's api.cpp.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use glam::{DMat4, DVec3, Vec3};

use super::lexer::{Lexer, Tok, Token};
use super::{CameraDesc, FilmDesc, Light, Loc, Notes, Scene, SceneError};
use crate::geometry::build;
use crate::geometry::Transform;
use crate::params::{Param, ParamSet, Value};
use crate::shape::{Material, Primitive, ShapeCommon, ShapeIds};
use crate::shapes::{Instance, ProtoShape, Prototype, ShapeSite};

/// Directives pbrt-v3 accepts that change nothing here.
const IGNORED_WITH_NAME_AND_PARAMS: [&str; 5] = [
    "Accelerator",
    "Integrator",
    "PixelFilter",
    "Sampler",
    "SurfaceIntegrator",
];

/// pbrt-v3 shapes that this project does not intersect yet.
const PBRT_SHAPES_NOT_YET: [&str; 2] = ["curve", "bilinearmesh"];

#[derive(Clone)]
struct GraphicsState {
    reverse_orientation: bool,
    material: Material,
    area_light: Option<Vec3>,
}

/// A file being read: its lexer and the one token looked at ahead.
struct Stream {
    lexer: Lexer,
    peeked: Option<Token>,
}

pub(super) struct Parser {
    streams: Vec<Stream>,
    // a file's text that stopped being tokens: the parser saw the end of the
    // input there, and this is the error to report instead of its own
    lex_error: Option<SceneError>,
    files: Vec<String>,
    // the directory of each file, by file index (a stream is gone once its
    // last token is read, so paths resolve through the token's file)
    dirs: Vec<PathBuf>,
    ctm: DMat4,
    transform_stack: Vec<(DMat4, Loc)>,
    attr_stack: Vec<(GraphicsState, DMat4, Loc)>,
    gs: GraphicsState,
    named_materials: HashMap<String, Material>,
    coord_systems: HashMap<String, DMat4>,
    in_world: bool,
    // the object being defined: its name, its shapes so far, its ObjectBegin
    object: Option<(String, Vec<ProtoShape>, Loc)>,
    objects: HashMap<String, Arc<Prototype>>,
    ids: ShapeIds,
    scene: Scene,
    last_loc: Loc,
    // bytes read through Include so far (see `MAX_INCLUDED_BYTES`)
    included_bytes: u64,
}

/// The most files a scene may include in all, counting each time a file is
/// included (26 files each including the next twice expand to 2²⁶
/// inclusions, which grew past 2.5 GB).
pub const MAX_INCLUDES: usize = 10_000;

/// The most bytes a scene may read through `Include` in all: 4 GiB.
pub const MAX_INCLUDED_BYTES: u64 = 4 << 30;

/// Parses the file at `path` (and what it includes).
pub fn parse_file(path: &Path) -> Result<Scene, SceneError> {
    let src = crate::input::read_text(path).map_err(|e| match e.line {
        // a position inside the file: reported as every scene error is
        Some(line) => SceneError {
            path: Some(path.display().to_string()),
            loc: Some(Loc {
                file: 0,
                line: line as u32,
                col: e.col.unwrap_or(1) as u32,
            }),
            msg: e.msg,
        },
        None => SceneError::plain(format!("cannot read scene '{}': {e}", path.display())),
    })?;
    parse_source(
        &src,
        &path.display().to_string(),
        path.parent().unwrap_or(Path::new(".")),
    )
}

/// Parses scene text; `name` is used in messages, `dir` resolves `Include`.
pub fn parse_source(src: &str, name: &str, dir: &Path) -> Result<Scene, SceneError> {
    let mut p = Parser {
        streams: Vec::new(),
        lex_error: None,
        files: vec![name.to_string()],
        included_bytes: 0,
        dirs: vec![dir.to_path_buf()],
        ctm: DMat4::IDENTITY,
        transform_stack: Vec::new(),
        attr_stack: Vec::new(),
        gs: GraphicsState {
            reverse_orientation: false,
            material: Material::default(),
            area_light: None,
        },
        named_materials: HashMap::new(),
        coord_systems: HashMap::new(),
        in_world: false,
        object: None,
        objects: HashMap::new(),
        ids: ShapeIds::default(),
        scene: Scene::empty(),
        last_loc: Loc {
            file: 0,
            line: 1,
            col: 1,
        },
    };
    p.streams.push(Stream {
        lexer: Lexer::new(src.to_string(), 0),
        peeked: None,
    });
    let result = p.run();
    let result = match p.lex_error.take() {
        Some(e) => Err(e),
        None => result,
    };
    match result {
        Ok(()) => {
            p.scene.files = p.files;
            p.scene.finish();
            Ok(p.scene)
        }
        Err(mut e) => {
            if let Some(loc) = e.loc {
                e.path = p.files.get(loc.file).cloned();
            }
            Err(e)
        }
    }
}

impl Parser {
    /// The next token without taking it; `None` at the end of the input, or
    /// where a file stops being tokens (kept in `lex_error`).
    fn peek(&mut self) -> Option<&Token> {
        if self.lex_error.is_some() {
            return None;
        }
        loop {
            let s = self.streams.last_mut()?;
            if s.peeked.is_none() {
                match s.lexer.next_token() {
                    Ok(Some(t)) => s.peeked = Some(t),
                    Ok(None) => {
                        self.streams.pop();
                        continue;
                    }
                    Err(e) => {
                        self.lex_error = Some(e);
                        return None;
                    }
                }
            }
            return self.streams.last()?.peeked.as_ref();
        }
    }

    fn next(&mut self) -> Option<Token> {
        self.peek()?;
        let t = self.streams.last_mut()?.peeked.take()?;
        self.last_loc = t.loc;
        Some(t)
    }

    fn err(&self, loc: Loc, msg: impl Into<String>) -> SceneError {
        SceneError::at(loc, msg)
    }

    fn expect_str(&mut self, what: &str, after: Loc) -> Result<(String, Loc), SceneError> {
        match self.next() {
            Some(Token {
                tok: Tok::Str(s),
                loc,
            }) => Ok((s, loc)),
            Some(t) => Err(self.err(t.loc, format!("expected {what} (a quoted string)"))),
            None => Err(self.err(after, format!("expected {what}, found the end of the file"))),
        }
    }

    /// `n` numbers, bracketed or not.
    fn numbers(&mut self, n: usize, what: &str, after: Loc) -> Result<Vec<f64>, SceneError> {
        let bracketed = matches!(self.peek(), Some(Token { tok: Tok::Open, .. }));
        if bracketed {
            self.next();
        }
        let mut out = Vec::with_capacity(n);
        for _ in 0..n {
            match self.next() {
                Some(Token {
                    tok: Tok::Num(s),
                    loc,
                }) => out.push(
                    s.parse::<f64>()
                        .map_err(|_| self.err(loc, format!("malformed number {s}")))?,
                ),
                Some(t) => {
                    return Err(self.err(
                        t.loc,
                        format!("{what} takes {n} numbers, found {}", describe(&t.tok)),
                    ))
                }
                None => {
                    return Err(self.err(
                        after,
                        format!("{what} takes {n} numbers, found the end of the file"),
                    ))
                }
            }
        }
        if bracketed {
            match self.next() {
                Some(Token {
                    tok: Tok::Close, ..
                }) => {}
                Some(t) => {
                    return Err(self.err(t.loc, format!("{what} takes {n} numbers; expected ']'")))
                }
                None => return Err(self.err(after, "expected ']', found the end of the file")),
            }
        }
        Ok(out)
    }

    fn params(&mut self) -> Result<ParamSet, SceneError> {
        let mut set = ParamSet::default();
        while let Some(Token {
            tok: Tok::Str(_), ..
        }) = self.peek()
        {
            let Some(Token {
                tok: Tok::Str(decl),
                loc,
            }) = self.next()
            else {
                break;
            };
            let values = match self.next() {
                Some(Token { tok: Tok::Open, .. }) => {
                    let mut v = Vec::new();
                    loop {
                        match self.next() {
                            Some(Token {
                                tok: Tok::Close, ..
                            }) => break,
                            Some(Token {
                                tok: Tok::Num(n), ..
                            }) => v.push(Value::Num(n)),
                            Some(Token {
                                tok: Tok::Str(s), ..
                            }) => v.push(Value::Str(s)),
                            Some(Token {
                                tok: Tok::Ident(s), ..
                            }) if s == "true" || s == "false" => v.push(Value::Str(s)),
                            Some(t) => {
                                return Err(self.err(
                                    t.loc,
                                    format!(
                                        "unexpected {} in the values of \"{decl}\"",
                                        describe(&t.tok)
                                    ),
                                ))
                            }
                            None => {
                                return Err(self
                                    .err(loc, format!("unclosed '[' in the values of \"{decl}\"")))
                            }
                        }
                    }
                    v
                }
                Some(Token {
                    tok: Tok::Num(n), ..
                }) => vec![Value::Num(n)],
                Some(Token {
                    tok: Tok::Str(s), ..
                }) => vec![Value::Str(s)],
                Some(Token {
                    tok: Tok::Ident(s), ..
                }) if s == "true" || s == "false" => vec![Value::Str(s)],
                Some(t) => {
                    return Err(self.err(
                        t.loc,
                        format!(
                            "expected a value for \"{decl}\", found {}",
                            describe(&t.tok)
                        ),
                    ))
                }
                None => {
                    return Err(self.err(
                        loc,
                        format!("expected a value for \"{decl}\", found the end of the file"),
                    ))
                }
            };
            let param = Param::new(&decl, values, loc)?;
            // pbrt-v3 keeps the last of two parameters of one name
            if let Some(k) = set.params.iter().position(|p| p.name == param.name) {
                let first = set.params.remove(k);
                let what = format!(
                    "\"{} {}\" given twice (the last one is used)",
                    first.ty, first.name
                );
                self.notes().ignore(what, first.loc);
            }
            set.params.push(param);
        }
        Ok(set)
    }

    fn notes(&mut self) -> &mut Notes {
        &mut self.scene.notes
    }

    fn report_unused(&mut self, what: &str, set: &ParamSet) {
        for p in set.unused() {
            let key = format!("parameter \"{}\" of {what}", p.decl());
            self.scene.notes.ignore(key, p.loc);
        }
    }

    fn require_world(&self, name: &str, loc: Loc, inside: bool) -> Result<(), SceneError> {
        if inside && !self.in_world {
            return Err(self.err(
                loc,
                format!("{name} is only allowed between WorldBegin and WorldEnd"),
            ));
        }
        if !inside && self.in_world {
            return Err(self.err(loc, format!("{name} is only allowed before WorldBegin")));
        }
        Ok(())
    }

    fn concat(&mut self, m: DMat4) {
        self.ctm *= m;
    }

    fn run(&mut self) -> Result<(), SceneError> {
        while let Some(t) = self.next() {
            let loc = t.loc;
            let Tok::Ident(name) = t.tok else {
                return Err(self.err(
                    loc,
                    format!("expected a directive, found {}", describe(&t.tok)),
                ));
            };
            self.directive(&name, loc)?;
        }
        if let Some((obj, _, loc)) = &self.object {
            let (obj, loc) = (obj.clone(), *loc);
            return Err(self.err(
                loc,
                format!("ObjectBegin \"{obj}\" without ObjectEnd: the object is never defined"),
            ));
        }
        if let Some((_, _, loc)) = self.attr_stack.last() {
            let loc = *loc;
            self.notes()
                .ignore("AttributeBegin without AttributeEnd".into(), loc);
        }
        Ok(())
    }

    fn directive(&mut self, name: &str, loc: Loc) -> Result<(), SceneError> {
        match name {
            "Translate" | "Scale" | "Rotate" | "LookAt" | "Transform" | "ConcatTransform"
            | "Identity" => {
                self.transform_directive(name, loc)?;
                // said here, not at the next Shape as "singular"
                if self
                    .ctm
                    .to_cols_array()
                    .iter()
                    .any(|x| !(x.abs() <= f32::MAX as f64))
                {
                    return Err(self.err(
                        loc,
                        format!("{name}: the current transform leaves the range of f32"),
                    ));
                }
                Ok(())
            }
            "CoordinateSystem" | "CoordSysTransform" | "ActiveTransform" | "TransformTimes" => {
                self.coordinate_directive(name, loc)
            }
            "ReverseOrientation" | "TransformBegin" | "TransformEnd" | "AttributeBegin"
            | "AttributeEnd" | "WorldBegin" | "WorldEnd" => self.block_directive(name, loc),
            "MakeNamedMedium" | "MediumInterface" | "Texture" | "Material"
            | "MakeNamedMaterial" | "NamedMaterial" => self.appearance_directive(name, loc),
            "LightSource" | "AreaLightSource" => self.light_directive(name, loc),
            "Shape" | "ObjectBegin" | "ObjectEnd" | "ObjectInstance" | "Include" | "Import" => {
                self.object_directive(name, loc)
            }
            "Camera" => self.camera(loc),
            "Film" => self.film(loc),
            n if IGNORED_WITH_NAME_AND_PARAMS.contains(&n) => {
                // options, as pbrt-v3 has them: before WorldBegin only
                self.require_world(n, loc, false)?;
                let (ty, _) = self.expect_str("a type name", loc)?;
                let params = self.params()?;
                if n == "Accelerator"
                    && ty == "bvh"
                    && params.string("splitmethod")?.as_deref() == Some("spatial")
                {
                    // the one accelerator setting read here: spatial splits
                    // for the meshes' trees (its other parameters noted)
                    self.scene.splits = crate::accel::spatial::Splits::Spatial;
                    self.report_unused("Accelerator \"bvh\"", &params);
                    return Ok(());
                }
                self.notes().ignore(format!("{n} \"{ty}\""), loc);
                Ok(())
            }
            other => Err(self.err(loc, format!("unknown directive '{other}'"))),
        }
    }

    /// The transform directives: each changes the current transform.
    fn transform_directive(&mut self, name: &str, loc: Loc) -> Result<(), SceneError> {
        match name {
            "Translate" => {
                let v = self.numbers(3, name, loc)?;
                self.concat(build::translate(DVec3::new(v[0], v[1], v[2])));
            }
            "Scale" => {
                let v = self.numbers(3, name, loc)?;
                self.concat(build::scale(DVec3::new(v[0], v[1], v[2])));
            }
            "Rotate" => {
                let v = self.numbers(4, name, loc)?;
                let m = build::rotate(v[0], DVec3::new(v[1], v[2], v[3]))
                    .ok_or_else(|| self.err(loc, "Rotate about a zero axis"))?;
                self.concat(m);
            }
            "LookAt" => {
                let v = self.numbers(9, name, loc)?;
                let m = build::look_at(
                    DVec3::new(v[0], v[1], v[2]),
                    DVec3::new(v[3], v[4], v[5]),
                    DVec3::new(v[6], v[7], v[8]),
                )
                .ok_or_else(|| {
                    self.err(
                        loc,
                        "LookAt: the up vector is parallel to the view direction, or eye = target",
                    )
                })?;
                self.concat(m);
            }
            "Transform" | "ConcatTransform" => {
                let v = self.numbers(16, name, loc)?;
                // pbrt-v3 reads the 16 numbers as the columns of the matrix.
                let m = DMat4::from_cols_slice(&v);
                // a projective matrix would make every path answer a different
                // question (the f32 path, Embree and the reference disagree)
                let bottom = [v[3], v[7], v[11], v[15]];
                if bottom != [0.0, 0.0, 0.0, 1.0] {
                    return Err(self.err(
                        loc,
                        format!(
                            "{name}: the matrix is not affine (its bottom row is {} {} {} {}, not 0 0 0 1)",
                            bottom[0], bottom[1], bottom[2], bottom[3]
                        ),
                    ));
                }
                if name == "Transform" {
                    self.ctm = m;
                } else {
                    self.concat(m);
                }
            }
            "Identity" => self.ctm = DMat4::IDENTITY,
            other => return Err(self.err(loc, format!("unknown directive '{other}'"))),
        }
        Ok(())
    }

    /// Named coordinate systems, and the motion-blur directives (read and ignored).
    fn coordinate_directive(&mut self, name: &str, loc: Loc) -> Result<(), SceneError> {
        match name {
            "CoordinateSystem" => {
                let (n, _) = self.expect_str("a coordinate system name", loc)?;
                self.coord_systems.insert(n, self.ctm);
            }
            "CoordSysTransform" => {
                let (n, nloc) = self.expect_str("a coordinate system name", loc)?;
                match self.coord_systems.get(&n) {
                    Some(m) => self.ctm = *m,
                    None => {
                        return Err(self.err(nloc, format!("unknown coordinate system \"{n}\"")))
                    }
                }
            }
            "ActiveTransform" => {
                let t = self.next();
                match t {
                    Some(Token {
                        tok: Tok::Ident(w), ..
                    }) if ["StartTime", "EndTime", "All"].contains(&w.as_str()) => {
                        self.notes()
                            .ignore("ActiveTransform (motion blur)".into(), loc);
                    }
                    Some(t) => {
                        return Err(
                            self.err(t.loc, "ActiveTransform takes StartTime, EndTime or All")
                        )
                    }
                    None => {
                        return Err(self.err(loc, "ActiveTransform takes StartTime, EndTime or All"))
                    }
                }
            }
            "TransformTimes" => {
                self.numbers(2, name, loc)?;
                self.notes()
                    .ignore("TransformTimes (motion blur)".into(), loc);
            }
            other => return Err(self.err(loc, format!("unknown directive '{other}'"))),
        }
        Ok(())
    }

    /// The directives that open and close blocks and flip the orientation.
    fn block_directive(&mut self, name: &str, loc: Loc) -> Result<(), SceneError> {
        match name {
            "ReverseOrientation" => self.gs.reverse_orientation = !self.gs.reverse_orientation,
            "TransformBegin" => self.transform_stack.push((self.ctm, loc)),
            "TransformEnd" => {
                let (m, _) = self
                    .transform_stack
                    .pop()
                    .ok_or_else(|| self.err(loc, "TransformEnd without TransformBegin"))?;
                self.ctm = m;
            }
            "AttributeBegin" => {
                self.require_world(name, loc, true)?;
                self.attr_stack.push((self.gs.clone(), self.ctm, loc));
            }
            "AttributeEnd" => {
                let (gs, m, _) = self
                    .attr_stack
                    .pop()
                    .ok_or_else(|| self.err(loc, "AttributeEnd without AttributeBegin"))?;
                self.gs = gs;
                self.ctm = m;
            }
            "WorldBegin" => {
                self.require_world(name, loc, false)?;
                self.in_world = true;
                self.ctm = DMat4::IDENTITY;
                self.coord_systems.insert("world".into(), self.ctm);
            }
            "WorldEnd" => {
                self.require_world(name, loc, true)?;
                self.in_world = false;
                self.scene.world_end = true;
            }
            other => return Err(self.err(loc, format!("unknown directive '{other}'"))),
        }
        Ok(())
    }

    /// Materials, textures and media.
    fn appearance_directive(&mut self, name: &str, loc: Loc) -> Result<(), SceneError> {
        match name {
            "MakeNamedMedium" => {
                self.expect_str("a medium name", loc)?;
                self.params()?;
                self.notes()
                    .ignore("MakeNamedMedium (participating media)".into(), loc);
            }
            "MediumInterface" => {
                self.expect_str("a medium name", loc)?;
                if let Some(Token {
                    tok: Tok::Str(_), ..
                }) = self.peek()
                {
                    self.next();
                }
                self.notes()
                    .ignore("MediumInterface (participating media)".into(), loc);
            }
            "Texture" => {
                self.require_world(name, loc, true)?;
                self.expect_str("a texture name", loc)?;
                self.expect_str("a texture type", loc)?;
                let (class, _) = self.expect_str("a texture class", loc)?;
                self.params()?;
                self.notes().ignore(format!("Texture \"{class}\""), loc);
            }
            "Material" => {
                self.require_world(name, loc, true)?;
                let (ty, _) = self.expect_str("a material type", loc)?;
                let set = self.params()?;
                self.gs.material = self.material(&ty, &set, loc, &format!("Material \"{ty}\""))?;
            }
            "MakeNamedMaterial" => {
                self.require_world(name, loc, true)?;
                let (n, _) = self.expect_str("a material name", loc)?;
                let set = self.params()?;
                let ty = set.string("type")?.unwrap_or_else(|| "matte".into());
                let m = self.material(&ty, &set, loc, &format!("MakeNamedMaterial \"{ty}\""))?;
                self.named_materials.insert(n, m);
            }
            "NamedMaterial" => {
                self.require_world(name, loc, true)?;
                let (n, nloc) = self.expect_str("a material name", loc)?;
                self.gs.material = *self.named_materials.get(&n).ok_or_else(|| {
                    self.err(nloc, format!("NamedMaterial \"{n}\" was never defined"))
                })?;
            }
            other => return Err(self.err(loc, format!("unknown directive '{other}'"))),
        }
        Ok(())
    }

    /// Lights and area lights.
    fn light_directive(&mut self, name: &str, loc: Loc) -> Result<(), SceneError> {
        match name {
            "LightSource" => {
                self.require_world(name, loc, true)?;
                let (ty, _) = self.expect_str("a light type", loc)?;
                let set = self.params()?;
                self.light(&ty, &set, loc)?;
            }
            "AreaLightSource" => {
                self.require_world(name, loc, true)?;
                let (ty, _) = self.expect_str("an area light type", loc)?;
                let set = self.params()?;
                // pbrt-v3 takes "area" as another name of "diffuse"
                if ty == "diffuse" || ty == "area" {
                    let l =
                        self.spectrum(&set, "L", Vec3::ONE, "AreaLightSource \"diffuse\"", loc)?;
                    let s = self.spectrum(
                        &set,
                        "scale",
                        Vec3::ONE,
                        "AreaLightSource \"diffuse\"",
                        loc,
                    )?;
                    set.bool("twosided", false)?;
                    self.gs.area_light = Some(l * s);
                    self.report_unused("AreaLightSource \"diffuse\"", &set);
                } else {
                    self.notes()
                        .ignore(format!("AreaLightSource \"{ty}\""), loc);
                }
            }
            other => return Err(self.err(loc, format!("unknown directive '{other}'"))),
        }
        Ok(())
    }

    /// Shapes, instancing and included files.
    fn object_directive(&mut self, name: &str, loc: Loc) -> Result<(), SceneError> {
        match name {
            "Shape" => {
                self.require_world(name, loc, true)?;
                let (ty, _) = self.expect_str("a shape type", loc)?;
                let set = self.params()?;
                self.shape(&ty, &set, loc)?;
            }
            "ObjectBegin" => {
                self.require_world(name, loc, true)?;
                let (obj, _) = self.expect_str("an object name", loc)?;
                if let Some((outer, _, at)) = &self.object {
                    return Err(self.err(
                        loc,
                        format!(
                            "ObjectBegin \"{obj}\" inside ObjectBegin \"{outer}\" (line {}): objects do not nest",
                            at.line
                        ),
                    ));
                }
                self.attr_stack.push((self.gs.clone(), self.ctm, loc));
                self.object = Some((obj, Vec::new(), loc));
            }
            "ObjectEnd" => {
                let Some((obj, shapes, begin)) = self.object.take() else {
                    return Err(self.err(loc, "ObjectEnd without ObjectBegin"));
                };
                if self.objects.contains_key(&obj) {
                    self.notes().ignore(
                        format!("an earlier definition of object \"{obj}\", replaced by this one"),
                        begin,
                    );
                }
                if let Some((gs, m, _)) = self.attr_stack.pop() {
                    self.gs = gs;
                    self.ctm = m;
                }
                let proto = Prototype {
                    name: obj.clone(),
                    shapes,
                    dirs: self.dirs.clone(),
                    objects: self.objects.clone(),
                };
                self.objects.insert(obj, Arc::new(proto));
            }
            "ObjectInstance" => {
                self.require_world(name, loc, true)?;
                let (obj, _) = self.expect_str("an object name", loc)?;
                self.instance(&obj, loc)?;
            }
            "Include" | "Import" => {
                let (f, floc) = self.expect_str("a file name", loc)?;
                self.include(&f, floc)?;
            }
            other => return Err(self.err(loc, format!("unknown directive '{other}'"))),
        }
        Ok(())
    }

    fn include(&mut self, file: &str, loc: Loc) -> Result<(), SceneError> {
        if self.streams.len() > 32 {
            return Err(self.err(loc, "Include nested more than 32 deep (a cycle?)"));
        }
        let dir = self.dirs.get(loc.file).cloned().unwrap_or_default();
        let path = dir.join(file);
        let src = crate::input::read_text(&path).map_err(|e| {
            let msg = match e.line {
                Some(_) => format!("cannot read included file: {}:{e}", path.display()),
                None => format!("cannot read included file '{}': {e}", path.display()),
            };
            self.err(loc, msg)
        })?;
        // each file once more: the main file is files[0]
        if self.files.len() > MAX_INCLUDES {
            return Err(self.err(
                loc,
                format!(
                    "more than {MAX_INCLUDES} files included in all (an Include that fans out?)"
                ),
            ));
        }
        self.included_bytes += src.len() as u64;
        if self.included_bytes > MAX_INCLUDED_BYTES {
            return Err(self.err(
                loc,
                format!(
                    "more than {} GiB read through Include in all (an Include that fans out?)",
                    MAX_INCLUDED_BYTES >> 30
                ),
            ));
        }
        let index = self.files.len();
        self.files.push(path.display().to_string());
        self.dirs
            .push(path.parent().map(Path::to_path_buf).unwrap_or_default());
        self.streams.push(Stream {
            lexer: Lexer::new(src, index),
            peeked: None,
        });
        Ok(())
    }

    fn spectrum(
        &mut self,
        set: &ParamSet,
        name: &str,
        default: Vec3,
        what: &str,
        loc: Loc,
    ) -> Result<Vec3, SceneError> {
        Ok(match set.rgb(name)? {
            None => default,
            Some(Ok(c)) => c,
            Some(Err(ty)) => {
                self.scene.notes.ignore(
                    format!("\"{ty} {name}\" of {what} (only rgb colours are used)"),
                    loc,
                );
                default
            }
        })
    }

    fn material(
        &mut self,
        ty: &str,
        set: &ParamSet,
        loc: Loc,
        what: &str,
    ) -> Result<Material, SceneError> {
        if ty == "none" || ty.is_empty() {
            return Ok(Material::None);
        }
        let kd = self.spectrum(set, "Kd", Vec3::splat(0.5), what, loc)?;
        if ty != "matte" {
            self.notes()
                .ignore(format!("{what} (rendered as diffuse with its Kd)"), loc);
        }
        self.report_unused(what, set);
        Ok(Material::Diffuse(kd))
    }

    fn camera(&mut self, loc: Loc) -> Result<(), SceneError> {
        self.require_world("Camera", loc, false)?;
        let (ty, _) = self.expect_str("a camera type", loc)?;
        let set = self.params()?;
        let world_to_camera =
            Transform::from_f64(self.ctm).map_err(|e| self.err(loc, format!("Camera: {e}")))?;
        self.coord_systems
            .insert("camera".into(), self.ctm.inverse());
        let mut cam = CameraDesc {
            world_to_camera,
            ..CameraDesc::default()
        };
        if ty == "perspective" {
            cam.fov = set.float("fov", 90.0)?;
            let half = set.float("halffov", -1.0)?;
            if half > 0.0 {
                cam.fov = 2.0 * half;
            }
            if !(cam.fov > 0.0 && cam.fov < 180.0) {
                return Err(self.err(loc, format!("Camera fov {} is not in (0, 180)", cam.fov)));
            }
            if let Some(sw) = set.floats("screenwindow")? {
                if sw.len() != 4 {
                    return Err(self.err(loc, "screenwindow takes 4 numbers"));
                }
                cam.screen_window = Some([sw[0], sw[1], sw[2], sw[3]]);
            }
            let fa = set.float("frameaspectratio", -1.0)?;
            cam.frame_aspect = (fa > 0.0).then_some(fa);
            self.report_unused("Camera \"perspective\"", &set);
        } else {
            self.notes().ignore(
                format!("Camera \"{ty}\" (a perspective camera is used)"),
                loc,
            );
        }
        self.scene.camera = Some(cam);
        Ok(())
    }

    fn film(&mut self, loc: Loc) -> Result<(), SceneError> {
        self.require_world("Film", loc, false)?;
        let (ty, _) = self.expect_str("a film type", loc)?;
        let set = self.params()?;
        let x = set.int("xresolution", 1280)?;
        let y = set.int("yresolution", 720)?;
        if !(1..=65536).contains(&x) || !(1..=65536).contains(&y) {
            return Err(self.err(loc, format!("Film resolution {x}x{y} is out of range")));
        }
        self.scene.film = FilmDesc {
            xres: x as u32,
            yres: y as u32,
            filename: set.string("filename")?,
        };
        if ty != "image" {
            self.notes().ignore(format!("Film \"{ty}\""), loc);
        }
        self.report_unused("Film \"image\"", &set);
        Ok(())
    }

    fn light(&mut self, ty: &str, set: &ParamSet, loc: Loc) -> Result<(), SceneError> {
        let what = format!("LightSource \"{ty}\"");
        let to_world =
            Transform::from_f64(self.ctm).map_err(|e| self.err(loc, format!("{what}: {e}")))?;
        let light = match ty {
            "point" => {
                let i = self.spectrum(set, "I", Vec3::ONE, &what, loc)?;
                let s = self.spectrum(set, "scale", Vec3::ONE, &what, loc)?;
                let from = set.point3("from", Vec3::ZERO)?;
                Light::Point {
                    pos: to_world.point(from),
                    intensity: i * s,
                }
            }
            "spot" => {
                let i = self.spectrum(set, "I", Vec3::ONE, &what, loc)?;
                let s = self.spectrum(set, "scale", Vec3::ONE, &what, loc)?;
                let from = set.point3("from", Vec3::ZERO)?;
                let to = set.point3("to", Vec3::Z)?;
                let cone = set.float("coneangle", 30.0)?;
                let delta = set.float("conedelta", 5.0)?;
                let dir = to_world.vector(to - from).try_normalize().ok_or_else(|| {
                    self.err(loc, "LightSource \"spot\": from and to are the same point")
                })?;
                Light::Spot {
                    pos: to_world.point(from),
                    dir,
                    intensity: i * s,
                    cos_total: cone.to_radians().cos(),
                    cos_falloff: (cone - delta).to_radians().cos(),
                }
            }
            "distant" => {
                let l = self.spectrum(set, "L", Vec3::ONE, &what, loc)?;
                let s = self.spectrum(set, "scale", Vec3::ONE, &what, loc)?;
                let from = set.point3("from", Vec3::ZERO)?;
                let to = set.point3("to", Vec3::Z)?;
                let w = to_world.vector(from - to).try_normalize().ok_or_else(|| {
                    self.err(
                        loc,
                        "LightSource \"distant\": from and to are the same point",
                    )
                })?;
                Light::Distant {
                    to_light: w,
                    radiance: l * s,
                }
            }
            _ => {
                self.notes().ignore(what, loc);
                return Ok(());
            }
        };
        self.report_unused(&what, set);
        self.scene.lights.push(light);
        Ok(())
    }

    /// `ObjectInstance "name"`: the object's prototype placed by the current
    /// transform, one shape of its own (its id, its material).
    fn instance(&mut self, obj: &str, loc: Loc) -> Result<(), SceneError> {
        if let Some((outer, _, _)) = &self.object {
            return Err(self.err(
                loc,
                format!("ObjectInstance \"{obj}\" inside ObjectBegin \"{outer}\": instances do not nest"),
            ));
        }
        let Some(proto) = self.objects.get(obj).cloned() else {
            return Err(self.err(
                loc,
                format!("ObjectInstance: no object \"{obj}\" (an object is defined by ObjectBegin before its instances)"),
            ));
        };
        let id = self.ids.next_id();
        if proto.shapes.is_empty() {
            self.notes().ignore(
                format!("ObjectInstance \"{obj}\" (the object has no shapes)"),
                loc,
            );
            return Ok(());
        }
        let o2w = Transform::from_f64(self.ctm)
            .map_err(|e| self.err(loc, format!("ObjectInstance \"{obj}\": {e}")))?;
        let common = ShapeCommon::new(o2w, self.gs.reverse_orientation, id);
        let shape = Arc::new(Instance::new(proto, self.ctm, common));
        self.scene.primitives.push(Primitive {
            shape,
            material: self.gs.material,
            emission: None,
        });
        self.scene.locs.push(Some(loc));
        Ok(())
    }

    fn shape(&mut self, ty: &str, set: &ParamSet, loc: Loc) -> Result<(), SceneError> {
        let id = self.ids.next_id();
        let what = format!("Shape \"{ty}\"");
        let Some(build) = crate::shapes::builder(ty) else {
            let why = if PBRT_SHAPES_NOT_YET.contains(&ty) {
                "not supported yet"
            } else {
                "unknown shape type"
            };
            self.scene.notes.skip(ty, loc, why);
            return Ok(());
        };
        let o2w =
            Transform::from_f64(self.ctm).map_err(|e| self.err(loc, format!("{what}: {e}")))?;
        let mut site = ShapeSite {
            name: ty,
            common: ShapeCommon::new(o2w, self.gs.reverse_orientation, id),
            loc,
            dirs: &self.dirs,
            objects: &self.objects,
            ignored: Vec::new(),
        };
        let params = self.object.is_some().then(|| set.clone());
        let shape = build(set, &mut site)?;
        for (what, at) in std::mem::take(&mut site.ignored) {
            self.scene.notes.ignore(what, at);
        }
        self.report_unused(&what, set);
        if let (Some((obj, shapes, _)), Some(params)) = (&mut self.object, params) {
            // a prototype's shape: built here to check it and to bound it, and
            // again for each instance, in world space, when a ray reaches it
            if self.gs.area_light.is_some() {
                self.scene.notes.ignore(
                    format!("AreaLightSource for a shape of object \"{obj}\" (an instance's shapes emit nothing)"),
                    loc,
                );
            }
            shapes.push(ProtoShape {
                ty: ty.to_string(),
                params: std::sync::Mutex::new(params),
                object_to_instance: self.ctm,
                reverse_orientation: self.gs.reverse_orientation,
                loc,
                shape,
            });
            return Ok(());
        }
        self.scene.primitives.push(Primitive {
            shape,
            material: self.gs.material,
            emission: self.gs.area_light,
        });
        self.scene.locs.push(Some(loc));
        Ok(())
    }
}

fn describe(t: &Tok) -> String {
    match t {
        Tok::Ident(s) => format!("'{s}'"),
        Tok::Num(n) => format!("the number {n}"),
        Tok::Str(s) => format!("the string \"{s}\""),
        Tok::Open => "'['".into(),
        Tok::Close => "']'".into(),
    }
}
