//! Every file of the importer's corpus (`tests/corpus/gltf/`, also the fuzz
//! seed corpus) goes through `lantern::gltf::load` and, strict, `load_with`:
//! `ok-*` files must import, `ok-bent-*` ones with a schema warning and a
//! strict error, `bad-<Variant>-*` files must fail with `GltfError::<Variant>`
//! in both modes, and nothing may panic. Then a deterministic mutation pass (byte flips, truncations,
//! splices) over the corpus and the test scenes in `tests/assets/` checks "no panic" on
//! thousands of broken inputs, so CI covers what the fuzz target explores.

use lantern::gltf::{self, GltfError, LoadOptions};
use lantern_tests::rng::Rng;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::{Path, PathBuf};

fn corpus_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("corpus/gltf")
}

fn corpus_files() -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(corpus_dir())
        .expect("corpus dir")
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "gltf" || e == "glb"))
        .collect();
    files.sort();
    files
}

/// The enum variant's name, from its Debug form.
fn variant(e: &GltfError) -> String {
    let s = format!("{e:?}");
    s.split(|c: char| !c.is_alphanumeric()).next().unwrap_or("").to_string()
}

fn load_no_panic(path: &Path, options: &LoadOptions) -> Result<gltf::GltfScene, GltfError> {
    catch_unwind(AssertUnwindSafe(|| gltf::load_with(path, options)))
        .unwrap_or_else(|_| panic!("{} panicked", path.display()))
}

#[test]
fn every_corpus_file_imports_or_fails_with_its_expected_error() {
    let files = corpus_files();
    assert!(files.len() >= 50, "corpus has only {} files", files.len());
    let (mut ok, mut bent, mut bad) = (0, 0, 0);
    for path in &files {
        let name = path.file_name().unwrap().to_str().unwrap();
        let result = load_no_panic(path, &LoadOptions::default());
        let strict = load_no_panic(path, &LoadOptions::strict());
        if name.starts_with("ok-") {
            let scene = result.unwrap_or_else(|e| panic!("{name}: {e}"));
            assert!(!scene.objects.is_empty(), "{name}: nothing to draw");
            let violations: Vec<_> = scene.warnings.iter().filter(|w| w.is_schema_violation()).collect();
            if name.starts_with("ok-bent-") {
                assert!(
                    !violations.is_empty(),
                    "{name}: no schema warning in {:?}",
                    scene.warnings
                );
                let e = strict
                    .err()
                    .unwrap_or_else(|| panic!("{name}: strict mode accepted it"));
                assert_eq!(Some(e), violations[0].strict_error(), "{name}");
                bent += 1;
            } else {
                assert!(violations.is_empty(), "{name}: {violations:?}");
                let s = strict.unwrap_or_else(|e| panic!("{name} (strict): {e}"));
                assert_eq!(s.warnings, scene.warnings, "{name}");
                ok += 1;
            }
        } else {
            let expected = name.strip_prefix("bad-").unwrap().split('-').next().unwrap();
            for (mode, result) in [("lenient", result), ("strict", strict)] {
                match result {
                    Ok(_) => panic!("{name}: imported ({mode}), expected {expected}"),
                    Err(e) => assert_eq!(variant(&e), expected, "{name} ({mode}): got {e:?}"),
                }
            }
            bad += 1;
        }
    }
    println!("{ok} good, {bent} bent and {bad} broken files behaved");
    assert!(ok >= 10 && bent >= 3 && bad >= 40);
}

#[test]
fn light_errors_name_the_light_and_field() {
    let cases = [
        ("bad-InvalidLight-range-zero.gltf", "range"),
        ("bad-InvalidLight-range-negative.gltf", "range"),
        ("bad-InvalidLight-inner-gt-outer.gltf", "spot.innerConeAngle"),
        ("bad-InvalidLight-inner-negative.gltf", "spot.innerConeAngle"),
        ("bad-InvalidLight-outer-gt-half-pi.gltf", "spot.outerConeAngle"),
        ("bad-InvalidLight-intensity-negative.gltf", "intensity"),
        ("bad-InvalidLight-intensity-overflow.gltf", "intensity"),
        ("bad-InvalidLight-color-negative.gltf", "color"),
        // Strict mode: a colour above 1 breaks the schema.
        ("ok-bent-light-color-over-one.gltf", "color"),
    ];
    for (file, want_field) in cases {
        match gltf::load_with(corpus_dir().join(file), &LoadOptions::strict()) {
            Err(GltfError::InvalidLight { light, field, reason }) => {
                // Each file has a valid point light 0 before the bad light 1.
                assert_eq!(light, 1, "{file}");
                assert_eq!(field, want_field, "{file}: {reason}");
                let msg = gltf::load_with(corpus_dir().join(file), &LoadOptions::strict())
                    .unwrap_err()
                    .to_string();
                assert!(msg.contains("light 1"), "{msg}");
            }
            other => panic!("{file}: {other:?}"),
        }
    }
}

fn mutate(rng: &mut Rng, input: &[u8]) -> Vec<u8> {
    let mut d = input.to_vec();
    for _ in 0..1 + rng.below(4) {
        match rng.below(6) {
            0 if !d.is_empty() => {
                let i = rng.below(d.len());
                d[i] ^= 1 << rng.below(8);
            }
            1 if !d.is_empty() => {
                let i = rng.below(d.len());
                d[i] = [0u8, 0xFF, b'9', b'-', b'"', b'{', b']'][rng.below(7)];
            }
            2 => d.truncate(rng.below(d.len() + 1)),
            3 if !d.is_empty() => {
                // Replace a digit run with a big, negative or fractional number.
                let i = rng.below(d.len());
                if d[i].is_ascii_digit() {
                    let j = (i..d.len()).find(|&j| !d[j].is_ascii_digit()).unwrap_or(d.len());
                    let with: &[u8] = [
                        &b"4294967295"[..],
                        b"-1",
                        b"0",
                        b"1e30",
                        b"18446744073709551615",
                        b"0.5",
                    ][rng.below(6)];
                    d.splice(i..j, with.iter().copied());
                }
            }
            4 if d.len() > 8 => {
                // Overwrite a little-endian u32 (GLB lengths, binary data).
                let i = rng.below(d.len() - 4);
                let v = [0u32, 1, 3, 12, 0xFFFF_FFFF, 0x8000_0000][rng.below(6)];
                d[i..i + 4].copy_from_slice(&v.to_le_bytes());
            }
            _ if d.len() > 2 => {
                // Duplicate or delete a span.
                let a = rng.below(d.len());
                let b = (a + rng.below(64)).min(d.len());
                if rng.below(2) == 0 {
                    let span: Vec<u8> = d[a..b].to_vec();
                    let at = rng.below(d.len());
                    d.splice(at..at, span);
                } else {
                    d.drain(a..b);
                }
            }
            _ => {}
        }
    }
    d
}

#[test]
fn mutated_inputs_never_panic() {
    let mut inputs: Vec<(String, Vec<u8>)> = corpus_files()
        .iter()
        .map(|p| (p.display().to_string(), std::fs::read(p).unwrap()))
        .collect();
    let assets = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets");
    for name in ["lamp-room.glb", "spot-gallery.gltf"] {
        let path = assets.join(name);
        let bytes = std::fs::read(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        inputs.push((name.to_string(), bytes));
    }
    let iterations: usize = std::env::var("LANTERN_MUTATIONS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(20000);
    let mut rng = Rng(0x9E37_79B9_7F4A_7C15);
    let (mut loaded, mut failed) = (0, 0);
    let corpus = corpus_dir();
    for k in 0..iterations {
        let (name, base) = &inputs[k % inputs.len()];
        let data = mutate(&mut rng, base);
        // Relative URIs resolve in the corpus dir (so external files are exercised too).
        let r = catch_unwind(AssertUnwindSafe(|| gltf::load_slice(&data, Some(&corpus))));
        match r {
            Ok(Ok(_)) => loaded += 1,
            Ok(Err(_)) => failed += 1,
            Err(_) => {
                let dump = std::env::temp_dir().join(format!("lantern-gltf-panic-{k}.bin"));
                std::fs::write(&dump, &data).unwrap();
                panic!("mutation {k} of {name} panicked; input saved to {}", dump.display());
            }
        }
    }
    println!("{iterations} mutations: {loaded} loaded, {failed} rejected with an error, 0 panics");
}
