//! One source for every constant the shader and Rust share: the WGSL
//! `const`s and `override`s, read by naga, against `lantern::gpu`.

use lantern::gpu::{SHADER_CONSTANTS, overrides};
use std::collections::BTreeMap;

fn module() -> naga::Module {
    let src = lantern::render::PHONG_WGSL;
    naga::front::wgsl::parse_str(src).unwrap_or_else(|e| panic!("{}", e.emit_to_string(src)))
}

fn literal(module: &naga::Module, init: naga::Handle<naga::Expression>) -> f64 {
    match module.global_expressions[init] {
        naga::Expression::Literal(naga::Literal::F32(v)) => v as f64,
        naga::Expression::Literal(naga::Literal::U32(v)) => v as f64,
        naga::Expression::Literal(naga::Literal::I32(v)) => v as f64,
        naga::Expression::Literal(naga::Literal::Bool(v)) => v as u8 as f64,
        ref e => panic!("constant initialised by {e:?}, not a literal"),
    }
}

#[test]
fn every_wgsl_const_is_a_rust_constant_with_the_same_value() {
    let module = module();
    let wgsl: BTreeMap<String, f64> = module
        .constants
        .iter()
        .map(|(_, c)| (c.name.clone().expect("named const"), literal(&module, c.init)))
        .collect();
    let rust: BTreeMap<String, f64> = SHADER_CONSTANTS.iter().map(|&(n, v)| (n.to_string(), v)).collect();
    // The f32 values the shader parses must be exactly the f32 values Rust uses.
    let as_f32 = |m: &BTreeMap<String, f64>| m.iter().map(|(k, v)| (k.clone(), *v as f32)).collect::<Vec<_>>();
    assert_eq!(
        as_f32(&wgsl),
        as_f32(&rust),
        "WGSL consts (left) and lantern::gpu::SHADER_CONSTANTS (right) differ"
    );
    println!("{} shared constants match", wgsl.len());
}

#[test]
fn the_override_names_the_renderer_sets_are_the_shaders_overrides() {
    let module = module();
    let mut wgsl: Vec<String> = module
        .overrides
        .iter()
        .map(|(_, o)| o.name.clone().expect("named override"))
        .collect();
    wgsl.sort();
    let mut rust: Vec<String> = overrides::ALL.iter().map(|s| s.to_string()).collect();
    rust.sort();
    assert_eq!(wgsl, rust);
}
