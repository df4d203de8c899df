//! The manifest of furprt's committed SPIR-V (`shaders/spv/manifest.tsv`): one line per compiled
//! variant, and the hash that ties each to its GLSL. Included by the generator
//! (`tools/furprt-shaders`, which writes it), by furprt's `build.rs` (which checks it on every
//! build, with no compiler) and by `tests/shaders.rs`, so all hash the same bytes.
//! docs/shaders.md describes the format.
//!
//! Invariant: a variant's `source_hash` is FNV-1a 64 over its source, every file it includes
//! (transitively, each once, in name order) and its definitions, with `\r\n` read as `\n` so a
//! checkout's line endings do not count. `spv_hash` is FNV-1a 64 over the `.spv` file's bytes.

use std::collections::BTreeSet;
use std::path::Path;

/// The manifest's file name inside `shaders/spv/`.
pub const FILE: &str = "manifest.tsv";

/// The command that regenerates the SPIR-V and the manifest, from the repository root.
pub const REGENERATE: &str = "cargo run --release -p furprt-shaders";

/// The manifest's column header, its first line after the comments.
const HEADER: &str = "name\tsource\tdefines\tsource_hash\tspv_hash\tcompiler";

/// One compiled variant.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Entry {
    /// The output's stem: `shaders/spv/{name}.spv`.
    pub name: String,
    /// The GLSL file, relative to `shaders/`.
    pub source: String,
    /// The macro definitions, in the order given to the compiler.
    pub defines: Vec<(String, String)>,
    /// [`source_hash`] when the SPIR-V was made.
    pub source_hash: u64,
    /// FNV-1a 64 of the SPIR-V file.
    pub spv_hash: u64,
    /// The compiler and its version.
    pub compiler: String,
}

/// FNV-1a 64 of `bytes`, continuing from `h` (start from [`FNV_OFFSET`]).
pub fn fnv1a(mut h: u64, bytes: &[u8]) -> u64 {
    for &b in bytes {
        h ^= b as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// FNV-1a 64's offset basis.
pub const FNV_OFFSET: u64 = 0xcbf2_9ce4_8422_2325;

/// A text file's bytes with `\r\n` read as `\n`.
pub fn text(path: &Path) -> Result<String, String> {
    std::fs::read_to_string(path)
        .map(|s| s.replace("\r\n", "\n"))
        .map_err(|e| format!("{}: {e}", path.display()))
}

/// The files `source` includes with `#include "name"`, transitively, each once, resolved in
/// `include_dir` as the compiler's include callback resolves them.
pub fn includes(include_dir: &Path, source: &str) -> Result<BTreeSet<String>, String> {
    let mut found = BTreeSet::new();
    let mut pending = vec![source.to_string()];
    while let Some(text_now) = pending.pop() {
        for line in text_now.lines() {
            let Some(rest) = line.trim_start().strip_prefix("#include") else {
                continue;
            };
            let name = rest.trim().trim_matches('"');
            if !name.is_empty() && found.insert(name.to_string()) {
                pending.push(text(&include_dir.join(name))?);
            }
        }
    }
    Ok(found)
}

/// The hash of what a variant's SPIR-V is made from: its source `file` under `shader_dir`, the
/// files it includes from `shader_dir/include`, and `defines`.
pub fn source_hash(
    shader_dir: &Path,
    file: &str,
    defines: &[(String, String)],
) -> Result<u64, String> {
    let source = text(&shader_dir.join(file))?;
    let mut h = FNV_OFFSET;
    let mut part = |name: &str, body: &str| {
        h = fnv1a(h, format!("{name}\n{}\n", body.len()).as_bytes());
        h = fnv1a(h, body.as_bytes());
    };
    part(file, &source);
    let include_dir = shader_dir.join("include");
    for inc in includes(&include_dir, &source)? {
        part(&format!("include/{inc}"), &text(&include_dir.join(&inc))?);
    }
    for (k, v) in defines {
        part("define", &format!("{k}={v}"));
    }
    Ok(h)
}

/// The manifest's text: a comment naming the regenerating command, the header, one line per
/// entry.
pub fn format(entries: &[Entry]) -> String {
    let mut s = format!(
        "# furprt's compiled shaders, made from shaders/ by `{REGENERATE}`; never edit by hand.\n\
         # build.rs fails when a source's hash no longer matches (docs/shaders.md).\n{HEADER}\n"
    );
    for e in entries {
        let defines = if e.defines.is_empty() {
            "-".to_string()
        } else {
            let d: Vec<String> = e.defines.iter().map(|(k, v)| format!("{k}={v}")).collect();
            d.join(" ")
        };
        s.push_str(&format!(
            "{}\t{}\t{}\t{:016x}\t{:016x}\t{}\n",
            e.name, e.source, defines, e.source_hash, e.spv_hash, e.compiler
        ));
    }
    s
}

/// Reads [`format`]'s text back.
pub fn parse(text: &str) -> Result<Vec<Entry>, String> {
    let mut lines = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.starts_with('#') && !l.trim().is_empty());
    match lines.next() {
        Some((_, h)) if h == HEADER => {}
        _ => return Err(format!("{FILE}: the header line is not `{HEADER}`")),
    }
    let hex = |n: usize, field: &str, v: &str| {
        u64::from_str_radix(v, 16)
            .map_err(|_| format!("{FILE} line {}: {field} `{v}` is not 16 hex digits", n + 1))
    };
    lines
        .map(|(n, line)| {
            let f: Vec<&str> = line.split('\t').collect();
            let [name, source, defines, sh, vh, compiler] = f[..] else {
                return Err(format!(
                    "{FILE} line {}: {} fields, 6 expected",
                    n + 1,
                    f.len()
                ));
            };
            let defines = if defines == "-" {
                vec![]
            } else {
                defines
                    .split(' ')
                    .map(|d| match d.split_once('=') {
                        Some((k, v)) => Ok((k.to_string(), v.to_string())),
                        None => Err(format!("{FILE} line {}: define `{d}` has no `=`", n + 1)),
                    })
                    .collect::<Result<_, _>>()?
            };
            Ok(Entry {
                name: name.to_string(),
                source: source.to_string(),
                defines,
                source_hash: hex(n, "source_hash", sh)?,
                spv_hash: hex(n, "spv_hash", vh)?,
                compiler: compiler.to_string(),
            })
        })
        .collect()
}

/// A checked manifest: its entries, and FNV-1a 64 of its text (which SPIR-V a build embeds).
#[derive(Debug)]
pub struct Checked {
    pub entries: Vec<Entry>,
    pub hash: u64,
}

/// Checks every entry of the manifest in `shader_dir/spv` against the sources and the SPIR-V
/// files: `Err` names the first variant whose source changed since its SPIR-V was made, or
/// whose SPIR-V is not the one made, with the command that regenerates them.
pub fn check(shader_dir: &Path) -> Result<Checked, String> {
    let spv_dir = shader_dir.join("spv");
    let manifest = text(&spv_dir.join(FILE))?;
    let entries = parse(&manifest)?;
    for e in &entries {
        let now = source_hash(shader_dir, &e.source, &e.defines)?;
        if now != e.source_hash {
            return Err(format!(
                "shader `{}` (shaders/{}) changed since its SPIR-V was made: run `{REGENERATE}`",
                e.name, e.source
            ));
        }
        let path = spv_dir.join(format!("{}.spv", e.name));
        let bytes = std::fs::read(&path)
            .map_err(|err| format!("{}: {err}: run `{REGENERATE}`", path.display()))?;
        if fnv1a(FNV_OFFSET, &bytes) != e.spv_hash {
            return Err(format!(
                "shaders/spv/{}.spv is not the SPIR-V its manifest names: run `{REGENERATE}`",
                e.name
            ));
        }
    }
    Ok(Checked {
        entries,
        hash: fnv1a(FNV_OFFSET, manifest.as_bytes()),
    })
}
