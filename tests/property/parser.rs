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

proptest! {
    #![proptest_config(ProptestConfig::with_cases(3000))]

    #[test]
    fn parsing_never_panics(tokens in prop::collection::vec(token(), 0..40)) {
        let src = format!("WorldBegin {}", tokens.join(" "));
        match parse_source(&src, "fuzz.pbrt", std::path::Path::new("/nonexistent")) {
            Ok(_) => {}
            Err(e) => prop_assert!(!e.msg.is_empty()),
        }
    }
}
