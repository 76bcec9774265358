//! The scene parser never panics: any sequence of pbrt-like tokens gives a
//! scene or an error with a position.

use proptest::prelude::*;
use ulpray::scene::parse_source;

fn token() -> impl Strategy<Value = String> {
    prop_oneof![
        prop::sample::select(vec![
            "WorldBegin",
            "WorldEnd",
            "AttributeBegin",
            "AttributeEnd",
            "TransformBegin",
            "TransformEnd",
            "Shape",
            "Translate",
            "Scale",
            "Rotate",
            "LookAt",
            "Transform",
            "ConcatTransform",
            "ReverseOrientation",
            "Material",
            "NamedMaterial",
            "MakeNamedMaterial",
            "LightSource",
            "AreaLightSource",
            "Camera",
            "Film",
            "CoordinateSystem",
            "CoordSysTransform",
            "Texture",
            "Include",
            "ObjectBegin",
            "ObjectEnd",
            "[",
            "]",
            "\"sphere\"",
            "\"disk\"",
            "\"hyperboloid\"",
            "\"heightfield\"",
            "\"nurbs\"",
            "\"loopsubdiv\"",
            "\"catmullclark\"",
            "\"trianglemesh\"",
            "\"integer nu\"",
            "\"integer nv\"",
            "\"float Pz\"",
            "\"integer uorder\"",
            "\"float uknots\"",
            "\"integer indices\"",
            "\"integer nverts\"",
            "\"point P\"",
            "\"string levels\"",
            "\"auto\"",
            "\"float radius\"",
            "\"point p1\"",
            "\"float phimax\"",
            "\"rgb Kd\"",
            "\"integer nlevels\"",
            "\"string type\"",
            "\"bool twosided\"",
            "\"true\"",
            "\"float\"",
            "\"matte\"",
            "\"point\"",
            "\"perspective\"",
            "#c\n",
            "\"",
        ])
        .prop_map(str::to_string),
        (-1e3f32..1e3).prop_map(|x| x.to_string()),
        prop::sample::select(vec!["0", "-0", "1e40", "nan", "1.5.2", "360", "-1"])
            .prop_map(str::to_string),
    ]
}

/// A whole `Shape` directive of a random type with one or two random
/// parameters, so that the shapes' own checks are reached, not only the
/// grammar's.
fn shape_directive() -> impl Strategy<Value = String> {
    let ty = prop::sample::select(vec![
        "sphere",
        "cylinder",
        "disk",
        "cone",
        "paraboloid",
        "hyperboloid",
        "trianglemesh",
        "heightfield",
        "nurbs",
        "loopsubdiv",
        "catmullclark",
    ]);
    let decl = prop::sample::select(vec![
        "float radius",
        "float zmin",
        "float phimax",
        "integer nu",
        "integer nv",
        "float Pz",
        "integer indices",
        "point P",
        "integer uorder",
        "float uknots",
        "integer levels",
        "integer nverts",
        "float tension",
        "string scheme",
    ]);
    let value = prop_oneof![
        (-3i32..12).prop_map(|x| x.to_string()),
        prop::sample::select(vec![
            "-1",
            "0",
            "1e40",
            "nan",
            "0.5",
            "\"auto\"",
            "\"butterfly\""
        ])
        .prop_map(str::to_string),
    ];
    (
        ty,
        prop::collection::vec((decl, prop::collection::vec(value, 0..7)), 0..3),
    )
        .prop_map(|(ty, params)| {
            let ps: Vec<String> = params
                .iter()
                .map(|(d, v)| format!("\"{d}\" [ {} ]", v.join(" ")))
                .collect();
            format!("Shape \"{ty}\" {}", ps.join(" "))
        })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(6000))]

    #[test]
    fn parsing_never_panics(tokens in prop::collection::vec(prop_oneof![3 => token(), 1 => shape_directive()], 0..40)) {
        let src = format!("WorldBegin {}", tokens.join(" "));
        match parse_source(&src, "fuzz.pbrt", std::path::Path::new("/nonexistent")) {
            Ok(_) => {}
            // every error of a scene text has a position in it
            Err(e) => {
                let text = e.to_string();
                prop_assert!(e.loc.is_some() && text.starts_with("fuzz.pbrt:"), "{}", text);
                prop_assert!(!e.msg.is_empty());
            }
        }
    }
}
