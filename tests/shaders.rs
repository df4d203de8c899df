//! The committed SPIR-V (`shaders/spv/`, docs/shaders.md): the manifest names exactly the files
//! there and the ones the library embeds, each is SPIR-V, and the drift guard build.rs runs
//! fails on a changed source or include and on a changed `.spv`, naming the shader and the
//! regenerating command. Whether the bytes are the compiler's is `.ci/run`'s
//! `furprt-shaders --check`, which needs shaderc.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

#[allow(dead_code)]
#[path = "../shaders/manifest.rs"]
mod manifest;

fn shader_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("shaders")
}

/// A copy of `shaders/` (sources, includes, host shaders and spv) in a temporary folder.
fn copy_of_shaders() -> tempfile::TempDir {
    let tmp = tempfile::tempdir().unwrap();
    fn copy(from: &Path, to: &Path) {
        std::fs::create_dir_all(to).unwrap();
        for e in std::fs::read_dir(from).unwrap().flatten() {
            let p = e.path();
            if p.is_dir() {
                copy(&p, &to.join(e.file_name()));
            } else {
                std::fs::copy(&p, to.join(e.file_name())).unwrap();
            }
        }
    }
    copy(&shader_dir(), tmp.path());
    tmp
}

/// FNV-1a 64, written here apart from the manifest's.
fn fnv(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf29ce484222325u64, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x100000001b3)
    })
}

#[test]
fn the_manifest_names_every_committed_and_embedded_variant() {
    let entries = manifest::check(&shader_dir()).unwrap().entries;
    let named: BTreeSet<String> = entries.iter().map(|e| e.name.clone()).collect();
    assert_eq!(named.len(), entries.len(), "a variant named twice");
    let files: BTreeSet<String> = std::fs::read_dir(shader_dir().join("spv"))
        .unwrap()
        .flatten()
        .filter_map(|e| {
            let n = e.file_name().into_string().unwrap();
            n.strip_suffix(".spv").map(str::to_string)
        })
        .collect();
    assert_eq!(
        named, files,
        "shaders/spv holds a file the manifest does not name, or lacks one"
    );
    // Every name the library's `spirv!` embeds (the mesh families are checked by their stems).
    let src =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("src/gpu/shaders.rs"))
            .unwrap();
    let mut embedded = 0;
    for part in src.split("spirv!(\"").skip(1) {
        let name = part.split('"').next().unwrap();
        if name != "$name" {
            assert!(
                named.contains(name),
                "{name} is embedded but not in the manifest"
            );
            embedded += 1;
        }
    }
    assert!(embedded > 20, "{embedded}");
    for stem in ["mesh", "mesh_fin"] {
        for l in [1, 3, 4, 7, 9, 13, 16] {
            for kind in ["vert_l", "fragment_l"] {
                assert!(
                    named.contains(&format!("{stem}_{kind}{l}")),
                    "{stem}_{kind}{l}"
                );
            }
        }
    }
    for e in &entries {
        let bytes =
            std::fs::read(shader_dir().join("spv").join(format!("{}.spv", e.name))).unwrap();
        assert_eq!(bytes.len() % 4, 0, "{}", e.name);
        assert_eq!(
            &bytes[..4],
            &0x0723_0203u32.to_le_bytes(),
            "{}: not SPIR-V",
            e.name
        );
        assert_eq!(fnv(&bytes), e.spv_hash, "{}", e.name);
        assert!(
            shader_dir().join(&e.source).is_file(),
            "{}: {}",
            e.name,
            e.source
        );
        assert!(e.compiler.starts_with("shaderc-rs "), "{}", e.compiler);
    }
}

#[test]
fn the_version_names_the_manifest_it_embeds() {
    let text = std::fs::read_to_string(shader_dir().join("spv/manifest.tsv")).unwrap();
    let hash = format!("{:016x}", fnv(text.replace("\r\n", "\n").as_bytes()));
    assert_eq!(furprt::gpu::shaders::MANIFEST_HASH, hash);
    assert_eq!(
        furprt::VERSION,
        format!("{} (shader manifest {hash})", env!("CARGO_PKG_VERSION"))
    );
}

/// Appends a comment to `file` under `dir`.
fn touch(dir: &Path, file: &str) {
    let p = dir.join(file);
    let mut s = std::fs::read_to_string(&p).unwrap();
    s.push_str("\n// an edit\n");
    std::fs::write(p, s).unwrap();
}

#[test]
fn a_changed_source_fails_the_guard_naming_the_shader_and_the_command() {
    let tmp = copy_of_shaders();
    assert!(manifest::check(tmp.path()).is_ok());
    touch(tmp.path(), "downsample.comp");
    let e = manifest::check(tmp.path()).unwrap_err();
    assert!(
        e.contains("`downsample_") && e.contains("shaders/downsample.comp"),
        "{e}"
    );
    assert!(e.contains(manifest::REGENERATE) && !e.contains('\n'), "{e}");
}

/// Each include, edited, fails the guard for a variant whose source includes it, directly or
/// through another include, as the text of the sources says (read here line by line).
#[test]
fn a_changed_include_fails_the_guard_for_the_shaders_that_include_it() {
    let entries = manifest::check(&shader_dir()).unwrap().entries;
    let inc_dir = shader_dir().join("include");
    let direct = |text: &str| -> Vec<String> {
        text.lines()
            .filter_map(|l| l.trim().strip_prefix("#include \""))
            .map(|r| r.trim_end_matches('"').to_string())
            .collect()
    };
    for inc in std::fs::read_dir(&inc_dir).unwrap().flatten() {
        let name = inc.file_name().into_string().unwrap();
        // The variants whose sources reach `name`.
        let reaches = |source: &str| {
            let mut seen = BTreeSet::new();
            let mut todo = direct(&std::fs::read_to_string(shader_dir().join(source)).unwrap());
            while let Some(i) = todo.pop() {
                if seen.insert(i.clone()) {
                    todo.extend(direct(&std::fs::read_to_string(inc_dir.join(&i)).unwrap()));
                }
            }
            seen.contains(&name)
        };
        let users: Vec<&manifest::Entry> = entries.iter().filter(|e| reaches(&e.source)).collect();
        assert!(!users.is_empty(), "{name} is included by no shader");
        let tmp = copy_of_shaders();
        touch(tmp.path(), &format!("include/{name}"));
        for e in &entries {
            let now = manifest::source_hash(tmp.path(), &e.source, &e.defines).unwrap();
            let used = users.iter().any(|u| u.name == e.name);
            assert_eq!(now != e.source_hash, used, "{name}, {}", e.name);
        }
        assert!(manifest::check(tmp.path()).is_err(), "{name}");
    }
}

#[test]
fn a_changed_spv_or_define_fails_the_guard() {
    let tmp = copy_of_shaders();
    let spv = tmp.path().join("spv/lit.spv");
    let mut bytes = std::fs::read(&spv).unwrap();
    let last = bytes.len() - 1;
    bytes[last] ^= 1;
    std::fs::write(&spv, bytes).unwrap();
    let e = manifest::check(tmp.path()).unwrap_err();
    assert!(
        e.contains("shaders/spv/lit.spv") && e.contains(manifest::REGENERATE),
        "{e}"
    );
    // The same source under other definitions hashes apart.
    let d = |v: &str| vec![("FORMAT".to_string(), v.to_string())];
    let a = manifest::source_hash(&shader_dir(), "downsample.comp", &d("rg16f")).unwrap();
    let b = manifest::source_hash(&shader_dir(), "downsample.comp", &d("rgba16f")).unwrap();
    assert_ne!(a, b);
    // Line endings do not count.
    let crlf = copy_of_shaders();
    let p = crlf.path().join("lit.comp");
    let text = std::fs::read_to_string(&p).unwrap().replace('\n', "\r\n");
    std::fs::write(&p, text).unwrap();
    assert!(manifest::check(crlf.path()).is_ok());
}

#[test]
fn the_manifest_reads_back_what_it_writes() {
    let text = std::fs::read_to_string(shader_dir().join("spv/manifest.tsv")).unwrap();
    let entries = manifest::parse(&text).unwrap();
    assert_eq!(manifest::format(&entries), text.replace("\r\n", "\n"));
    let bad = text.replacen("\t", " ", 1);
    assert!(manifest::parse(&bad).is_err());
}
