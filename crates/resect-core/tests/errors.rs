//! The errors' fields and reasons: what the entry points report as (name, value) pairs, one example of every
//! variant, and the agreement of the fields with the messages.

use resect_core::camera::Rays;
use resect_core::error::Configuration;
use resect_core::estimate::{
    ransac_pnp, solve_gpnp, solve_pnp, GpnpMethod, GpnpOptions, Method, SolveOptions,
};
use resect_core::robust::RansacOptions;
use resect_core::{sim, Error, FieldValue};

mod common;
use common::collinear_points;

/// One error of every variant.
fn one_of_each() -> Vec<Error> {
    vec![
        Error::LengthMismatch {
            argument: "bearings",
            actual: 7,
            reference: "object_points",
            expected: 8,
        },
        Error::NotFinite {
            argument: "pixels",
            index: 3,
            value: vec![1.0, f64::NAN],
        },
        Error::NotADirection {
            argument: "bearings",
            index: 2,
            value: vec![0.0, 0.0, 0.0],
        },
        Error::OutOfRange {
            parameter: "confidence",
            value: 1.5,
            requirement: "in (0, 1)",
        },
        Error::UnknownName {
            what: "PnP method",
            name: "nope".into(),
            choices: vec!["auto", "dlt"],
        },
        Error::TooFewPoints {
            method: "epnp",
            required: 4,
            actual: 3,
        },
        Error::WrongCount {
            method: "np3p",
            required: 3,
            actual: 5,
            hint: "use method \"auto\"",
        },
        Error::TooFewDistinctPoints {
            method: "epnp",
            required: 4,
            distinct: 3,
            total: 9,
        },
        Error::WrongSceneKind {
            method: "ippe",
            coplanar: false,
        },
        Error::BehindImagePlane {
            method: "posit",
            required: 4,
            in_front: 2,
            behind: vec![0, 3],
        },
        Error::DegenerateConfiguration {
            configuration: Configuration::ParallelRays,
        },
        Error::NoPoseFound {
            method: "p3p",
            count: 4,
            what: "points",
        },
        Error::TooFewFeatures {
            method: "solve_pnpl",
            required: 3,
            points: 1,
            lines: 1,
        },
        Error::ZeroLengthLine {
            argument: "line_pixels",
            index: 2,
        },
        Error::InvalidInput("bad".into()),
        Error::Degenerate("flat".into()),
        Error::NoSolution("none".into()),
    ]
}

/// The position of the error's variant in [`one_of_each`]: a variant added to `Error` fails to compile here
/// until it has its example.
fn variant(e: &Error) -> usize {
    match e {
        Error::LengthMismatch { .. } => 0,
        Error::NotFinite { .. } => 1,
        Error::NotADirection { .. } => 2,
        Error::OutOfRange { .. } => 3,
        Error::UnknownName { .. } => 4,
        Error::TooFewPoints { .. } => 5,
        Error::WrongCount { .. } => 6,
        Error::TooFewDistinctPoints { .. } => 7,
        Error::WrongSceneKind { .. } => 8,
        Error::BehindImagePlane { .. } => 9,
        Error::DegenerateConfiguration { .. } => 10,
        Error::NoPoseFound { .. } => 11,
        Error::TooFewFeatures { .. } => 12,
        Error::ZeroLengthLine { .. } => 13,
        Error::InvalidInput(_) => 14,
        Error::Degenerate(_) => 15,
        Error::NoSolution(_) => 16,
    }
}

#[test]
fn the_examples_are_one_of_each_variant() {
    let positions: Vec<usize> = one_of_each().iter().map(variant).collect();
    assert_eq!(positions, (0..17).collect::<Vec<_>>());
}

fn field<'a>(e: &'a Error, name: &str) -> Option<FieldValue<'a>> {
    e.fields()
        .into_iter()
        .find(|(n, _)| *n == name)
        .map(|(_, v)| v)
}

#[test]
fn every_variant_has_its_own_snake_case_reason() {
    let errors = one_of_each();
    let reasons: Vec<&str> = errors.iter().map(|e| e.reason()).collect();
    for (i, r) in reasons.iter().enumerate() {
        assert!(
            !r.is_empty() && r.chars().all(|c| c.is_ascii_lowercase() || c == '_'),
            "{r}"
        );
        assert!(!reasons[..i].contains(r), "{r} twice");
    }
    assert_eq!(
        reasons[..4],
        [
            "length_mismatch",
            "not_finite",
            "not_a_direction",
            "out_of_range"
        ]
    );
    assert_eq!(errors[10].reason(), "degenerate_configuration");
}

#[test]
fn the_fields_are_the_variants_fields_in_order() {
    let errors = one_of_each();
    let names = |e: &Error| -> Vec<&str> { e.fields().into_iter().map(|(n, _)| n).collect() };
    assert_eq!(
        names(&errors[0]),
        ["argument", "actual", "reference", "expected"]
    );
    assert_eq!(
        errors[0].fields(),
        vec![
            ("argument", FieldValue::Str("bearings")),
            ("actual", FieldValue::Int(7)),
            ("reference", FieldValue::Str("object_points")),
            ("expected", FieldValue::Int(8)),
        ]
    );
    assert_eq!(
        field(&errors[2], "value"),
        Some(FieldValue::Floats(&[0.0; 3]))
    );
    assert_eq!(field(&errors[3], "value"), Some(FieldValue::Float(1.5)));
    assert_eq!(
        field(&errors[4], "choices"),
        Some(FieldValue::Strs(&["auto", "dlt"]))
    );
    assert_eq!(field(&errors[8], "coplanar"), Some(FieldValue::Bool(false)));
    assert_eq!(field(&errors[9], "behind"), Some(FieldValue::Ints(&[0, 3])));
    assert_eq!(
        field(&errors[10], "configuration"),
        Some(FieldValue::Str("parallel_rays"))
    );
    for e in &errors[14..] {
        assert!(e.fields().is_empty(), "{e:?}");
    }
    for e in &errors {
        let n = names(e);
        for (i, name) in n.iter().enumerate() {
            assert!(!n[..i].contains(name), "{name} twice in {e:?}");
        }
    }
}

#[test]
fn the_fields_are_what_the_message_says() {
    // every name and count a field holds is in the message (the configuration is named, not quoted, there)
    for e in one_of_each() {
        let message = e.to_string();
        for (name, value) in e.fields() {
            let text = match value {
                FieldValue::Str(s) if name != "configuration" => s.to_string(),
                FieldValue::Int(i) => i.to_string(),
                FieldValue::Float(v) => v.to_string(),
                FieldValue::Strs(s) => s.join(", "),
                _ => continue,
            };
            assert!(
                message.contains(&text),
                "{name} = {text} not in {message:?}"
            );
        }
    }
}

#[test]
fn configurations_have_distinct_names() {
    let all = [
        Configuration::CoincidentPoints,
        Configuration::CollinearPoints,
        Configuration::CollinearGeneralized,
        Configuration::ParallelRays,
        Configuration::CentralRays,
        Configuration::ParallelLines,
        Configuration::ConcurrentLines,
    ];
    let names: Vec<&str> = all.iter().map(|c| c.name()).collect();
    assert_eq!(
        names,
        [
            "coincident_points",
            "collinear_points",
            "collinear_generalized",
            "parallel_rays",
            "central_rays",
            "parallel_lines",
            "concurrent_lines"
        ]
    );
}

#[test]
fn the_entry_points_report_their_fields() {
    let s = sim::wang_zhao_scene(8, 0.0, false, None, 11).unwrap();
    let bearings = s.bearings();
    let options = SolveOptions::default();

    let e = solve_pnp(
        &s.object_points,
        &bearings[..7],
        Method::Auto,
        &options,
        None,
    )
    .unwrap_err();
    assert_eq!(e.reason(), "length_mismatch");
    assert_eq!(field(&e, "argument"), Some(FieldValue::Str("bearings")));
    assert_eq!(field(&e, "expected"), Some(FieldValue::Int(8)));
    assert_eq!(field(&e, "actual"), Some(FieldValue::Int(7)));

    let mut points = s.object_points.clone();
    points[3].y = f64::NAN;
    let e = solve_pnp(&points, &bearings, Method::Auto, &options, None).unwrap_err();
    assert_eq!(e.reason(), "not_finite");
    assert_eq!(
        field(&e, "argument"),
        Some(FieldValue::Str("object_points"))
    );
    assert_eq!(field(&e, "index"), Some(FieldValue::Int(3)));

    let e = solve_pnp(
        &s.object_points[..5],
        &bearings[..5],
        Method::Dlt,
        &options,
        None,
    )
    .unwrap_err();
    assert_eq!(e.reason(), "too_few_points");
    assert_eq!(field(&e, "method"), Some(FieldValue::Str("dlt")));
    assert_eq!(field(&e, "required"), Some(FieldValue::Int(6)));
    assert_eq!(field(&e, "actual"), Some(FieldValue::Int(5)));

    let line = collinear_points();
    let e = solve_pnp(&line, &bearings[..6], Method::Auto, &options, None).unwrap_err();
    assert_eq!(e.reason(), "degenerate_configuration");
    assert_eq!(
        field(&e, "configuration"),
        Some(FieldValue::Str("collinear_points"))
    );

    let e = Method::from_name("nope").unwrap_err();
    assert_eq!(e.reason(), "unknown_name");
    assert_eq!(field(&e, "name"), Some(FieldValue::Str("nope")));
    let names: Vec<&str> = Method::ALL.iter().map(|m| m.name()).collect();
    assert_eq!(field(&e, "choices"), Some(FieldValue::Strs(&names)));

    // a generalized problem with a ray too few: the rays are the argument
    let g = sim::chen_chang_scene(10, 90.0, 0.0, (1.0, 10.0), 1).unwrap();
    let short = Rays::new(
        g.rays.origins[..9].to_vec(),
        g.rays.directions[..9].to_vec(),
    )
    .unwrap();
    let e = solve_gpnp(
        &g.object_points,
        &short,
        GpnpMethod::Auto,
        &GpnpOptions::default(),
    )
    .unwrap_err();
    assert_eq!(e.reason(), "length_mismatch");
    assert_eq!(field(&e, "argument"), Some(FieldValue::Str("rays")));
    assert_eq!(
        e.to_string(),
        "object_points has 10 points but rays has 9; give one ray per object point"
    );
}

#[test]
fn a_renamed_parameter_is_reported_under_the_callers_name() {
    let s = sim::wang_zhao_scene(8, 0.0, false, None, 3).unwrap();
    let options = RansacOptions {
        confidence: 1.0,
        ..RansacOptions::default()
    };
    let e = ransac_pnp(&s.object_points, &s.bearings(), None, &options).unwrap_err();
    assert_eq!(e.reason(), "out_of_range");
    assert_eq!(field(&e, "value"), Some(FieldValue::Float(1.0)));
    assert_eq!(
        e.to_string(),
        "confidence must be in (0, 1), e.g. 0.9999, got 1"
    );
    let e = e.renamed("confidence", "ransac_confidence");
    assert_eq!(
        field(&e, "parameter"),
        Some(FieldValue::Str("ransac_confidence"))
    );
    assert_eq!(e.argument(), Some("ransac_confidence"));
    // an argument of another name is left alone, and a renamed argument reads with spaces in the message
    let e = Error::LengthMismatch {
        argument: "bearings",
        actual: 3,
        reference: "object_points",
        expected: 4,
    };
    assert_eq!(e.clone().renamed("pixels", "image_points"), e);
    assert_eq!(
        e.renamed("bearings", "image_points").to_string(),
        "object_points has 4 points but image_points has 3; give one image point per object point"
    );
}
