//! Every WGSL file parses and validates with naga, and every struct shared
//! with Rust has exactly the Rust `Gpu*` layout.

use lantern::gpu::SHARED_LAYOUTS;
use std::path::Path;

fn wgsl_files() -> Vec<std::path::PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shaders");
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .expect("shaders/ exists")
        .map(|e| e.expect("dir entry").path())
        .filter(|p| p.extension().is_some_and(|x| x == "wgsl"))
        .collect();
    files.sort();
    assert!(!files.is_empty(), "no WGSL files in {}", dir.display());
    files
}

fn validate(source: &str) -> (naga::Module, naga::valid::ModuleInfo) {
    let module = naga::front::wgsl::parse_str(source).unwrap_or_else(|e| panic!("{}", e.emit_to_string(source)));
    let info = naga::valid::Validator::new(naga::valid::ValidationFlags::all(), naga::valid::Capabilities::all())
        .validate(&module)
        .unwrap_or_else(|e| panic!("{}", e.emit_to_string(source)));
    (module, info)
}

#[test]
fn every_wgsl_file_validates() {
    for path in wgsl_files() {
        let source = std::fs::read_to_string(&path).expect("read shader");
        validate(&source);
        println!("validated {}", path.display());
    }
}

/// The WGSL sources the crate compiles (everything it `include_str!`s from `shaders/`).
const COMPILED: &[(&str, &str)] = &[
    ("phong.wgsl", lantern::render::PHONG_WGSL),
    ("output.wgsl", lantern::render::output::OUTPUT_WGSL),
];

#[test]
fn shaders_holds_only_the_wgsl_the_crate_compiles() {
    // shaders/ is the one home of WGSL, and nothing there is dead: a file added
    // without being compiled in (or left behind after a rename) fails here,
    // and so does anything in shaders/ that is not WGSL.
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shaders");
    let mut names = Vec::new();
    for entry in std::fs::read_dir(&dir).expect("shaders/ exists") {
        let path = entry.expect("dir entry").path();
        let name = path.file_name().unwrap().to_string_lossy().into_owned();
        assert!(
            path.extension().is_some_and(|x| x == "wgsl"),
            "{name}: shaders/ holds WGSL only"
        );
        let disk = std::fs::read_to_string(&path).expect("read shader");
        let compiled = COMPILED.iter().find(|(n, _)| *n == name);
        let Some((_, source)) = compiled else {
            panic!("shaders/{name} is not compiled into lantern (not in lantern::render)")
        };
        assert!(
            *source == disk,
            "shaders/{name} differs from the source the crate compiled"
        );
        names.push(name);
    }
    names.sort();
    let mut expected: Vec<_> = COMPILED.iter().map(|(n, _)| n.to_string()).collect();
    expected.sort();
    assert_eq!(names, expected, "every compiled source is a file in shaders/");
}

#[test]
fn shared_struct_layouts_match_rust() {
    let (module, _) = validate(lantern::render::PHONG_WGSL);
    let mut layouter = naga::proc::Layouter::default();
    layouter.update(module.to_ctx()).expect("layout");
    for &(name, size, fields) in SHARED_LAYOUTS {
        let (handle, ty) = module
            .types
            .iter()
            .find(|(_, t)| t.name.as_deref() == Some(name))
            .unwrap_or_else(|| panic!("struct {name} is not in the WGSL"));
        let naga::TypeInner::Struct { members, span } = &ty.inner else {
            panic!("{name} is not a struct")
        };
        assert_eq!(*span as usize, size, "{name}: WGSL size {span}, Rust size {size}");
        assert_eq!(layouter[handle].size as usize, size, "{name}: layouter size");
        let wgsl: Vec<(&str, usize)> = members
            .iter()
            .map(|m| (m.name.as_deref().unwrap_or("?"), m.offset as usize))
            .collect();
        assert_eq!(wgsl, fields.to_vec(), "{name}: field names and offsets differ");
        println!("{name}: {size} bytes, {} fields match", fields.len());
    }
}
