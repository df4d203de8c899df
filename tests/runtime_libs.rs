//! Every shared library furprt maps at run time, `dlopen`ed ones included, comes from a
//! Debian package that tools/setup.sh brings onto a fresh Debian 12 (minbase) machine.
//!
//! The libraries are not listed by hand: `furprt render` (the GPU bake and a mesh frame under
//! the validation layer) and `furprt view` (a window on Xvfb) run with the dynamic linker's
//! own trace (`LD_DEBUG=libs,files`), which records every object it maps, by `DT_NEEDED` or by
//! `dlopen` (winit's X11 libraries, the Vulkan loader, lavapipe, the layer). Each object is
//! resolved to its package with `dpkg -S`; a package counts as installed by setup.sh when it
//! is in setup.sh's list, is on every minbase system (priority required, essential, or apt),
//! or is a dependency, transitively, of one of those. A library from any other package fails
//! the test, naming the library and the package.

mod common;

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;
use std::process::Command;

use common::xvfb::Xvfb;

const SCENE: &str = "[volume]\nwidth = 8\nheight = 8\nshells = 4\n\
[bake]\nbands = 2\ndirections = 32\n\
[render]\nwidth = 64\nheight = 48\n\
[[layers]]\ncount = 40\nbase_width = [0.5, 1.5]\nlength = [0.5, 1.0]\n";

fn have_dpkg() -> bool {
    Command::new("dpkg-query").arg("--version").output().is_ok()
}

/// The packages in setup.sh's `packages=( … )` array.
fn setup_packages() -> Vec<String> {
    let text =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("tools/setup.sh"))
            .unwrap();
    let start = text
        .find("packages=(")
        .expect("setup.sh has a packages=( … ) list")
        + 10;
    let end = start + text[start..].find(')').unwrap();
    text[start..end]
        .split_whitespace()
        .map(str::to_owned)
        .collect()
}

/// Runs furprt with the dynamic linker's trace written into `trace`.
fn traced(dir: &Path, trace: &Path, display: Option<&str>, args: &[&str]) {
    let mut c = Command::new(env!("CARGO_BIN_EXE_furprt"));
    c.args(args)
        .current_dir(dir)
        .env("FURPRT_CACHE", dir.join("cache"))
        .env("LD_DEBUG", "libs,files")
        .env("LD_DEBUG_OUTPUT", trace.join("ld"))
        .env_remove("WAYLAND_DISPLAY");
    match display {
        Some(d) => c.env("DISPLAY", d),
        None => c.env_remove("DISPLAY"),
    };
    let out = c.output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "furprt {args:?} failed:\n{err}");
}

/// The files the dynamic linker mapped, from its trace: each `file=NAME [n];  generating link
/// map` line is a mapped object, found at the path of the `trying file=PATH` line before it
/// (or at NAME itself when NAME is a path, as the Vulkan loader's `dlopen`s of drivers are).
fn mapped_objects(trace: &Path) -> BTreeSet<String> {
    let mut objects = BTreeSet::new();
    for entry in std::fs::read_dir(trace).unwrap() {
        let text = std::fs::read_to_string(entry.unwrap().path()).unwrap();
        let mut tried: Option<String> = None;
        for line in text.lines() {
            let line = line.split_once(':').map_or(line, |(_, rest)| rest).trim();
            if let Some(path) = line.strip_prefix("trying file=") {
                tried = Some(path.to_owned());
            } else if let Some(rest) = line.strip_prefix("file=") {
                if let Some((name, _)) = rest.split_once(" [") {
                    if rest.ends_with("generating link map") {
                        let path = if name.contains('/') {
                            Some(name.to_owned())
                        } else {
                            tried.take()
                        };
                        objects.insert(path.unwrap_or_else(|| name.to_owned()));
                    }
                }
            }
        }
    }
    objects
}

/// The package shipping `path`, by `dpkg -S`; Debian 12 merged /lib into /usr/lib but dpkg's
/// database keeps each file under the path its package names, so both spellings are tried.
fn owner(path: &str) -> Option<String> {
    let mut candidates = vec![path.to_owned()];
    if let Some(rest) = path.strip_prefix("/usr") {
        candidates.push(rest.to_owned());
    } else {
        candidates.push(format!("/usr{path}"));
    }
    if let Ok(real) = std::fs::canonicalize(path) {
        let real = real.display().to_string();
        if let Some(rest) = real.strip_prefix("/usr") {
            candidates.push(rest.to_owned());
        }
        candidates.push(real);
    }
    for c in candidates {
        let out = Command::new("dpkg").args(["-S", &c]).output().unwrap();
        if out.status.success() {
            let text = String::from_utf8_lossy(&out.stdout);
            let line = text.lines().next()?;
            let (pkgs, _) = line.split_once(": ")?;
            let first = pkgs.split(", ").next()?;
            return Some(first.split(':').next()?.to_owned());
        }
    }
    None
}

/// Installed packages: each one's dependencies (`Pre-Depends` and `Depends`, alternatives
/// resolved to the installed ones, virtual names to their installed providers), and the set
/// every minbase system has (priority required, essential, and apt).
struct Installed {
    deps: BTreeMap<String, Vec<String>>,
    minbase: BTreeSet<String>,
}

impl Installed {
    fn read() -> Installed {
        let out = Command::new("dpkg-query")
            .args([
                "-W",
                "-f=${db:Status-Abbrev}\t${Package}\t${Priority}\t${Essential}\t${Provides}\t${Pre-Depends}, ${Depends}\n",
            ])
            .output()
            .unwrap();
        let text = String::from_utf8_lossy(&out.stdout).into_owned();
        let name = |s: &str| {
            s.trim()
                .split([' ', '('])
                .next()
                .unwrap()
                .split(':')
                .next()
                .unwrap()
                .to_owned()
        };
        let mut rows = Vec::new();
        let mut providers: BTreeMap<String, Vec<String>> = BTreeMap::new();
        let mut minbase = BTreeSet::from(["apt".to_owned()]);
        for line in text.lines() {
            let f: Vec<&str> = line.split('\t').collect();
            if f.len() < 6 || !f[0].starts_with("ii") {
                continue;
            }
            let pkg = f[1].to_owned();
            if f[2] == "required" || f[3] == "yes" {
                minbase.insert(pkg.clone());
            }
            for p in f[4].split(',').filter(|p| !p.trim().is_empty()) {
                providers.entry(name(p)).or_default().push(pkg.clone());
            }
            providers.entry(pkg.clone()).or_default().push(pkg.clone());
            rows.push((pkg, f[5].to_owned()));
        }
        let mut deps = BTreeMap::new();
        for (pkg, depends) in rows {
            let mut d = Vec::new();
            for clause in depends.split(',').filter(|c| !c.trim().is_empty()) {
                // The first alternative that something installed provides.
                if let Some(p) = clause
                    .split('|')
                    .find_map(|alt| providers.get(&name(alt)).and_then(|v| v.first()))
                {
                    d.push(p.clone());
                }
            }
            deps.insert(pkg, d);
        }
        Installed { deps, minbase }
    }

    /// What a minbase machine has after installing `listed`: the transitive closure.
    fn closure(&self, listed: &[String]) -> BTreeSet<String> {
        let mut have = BTreeSet::new();
        let mut todo: Vec<String> = listed.iter().chain(&self.minbase).cloned().collect();
        while let Some(p) = todo.pop() {
            if have.insert(p.clone()) {
                todo.extend(self.deps.get(&p).into_iter().flatten().cloned());
            }
        }
        have
    }
}

/// Each mapped library whose package `listed` does not bring in, one line each.
fn missing(
    libraries: &BTreeMap<String, Option<String>>,
    installed: &Installed,
    listed: &[String],
) -> Vec<String> {
    let have = installed.closure(listed);
    libraries
        .iter()
        .filter_map(|(lib, pkg)| match pkg {
            None => Some(format!("{lib}: no Debian package ships it")),
            Some(p) if !have.contains(p) => Some(format!(
                "{lib}: from package {p}, which tools/setup.sh does not install"
            )),
            Some(_) => None,
        })
        .collect()
}

#[test]
fn every_library_furprt_loads_comes_from_a_package_setup_installs() {
    if !have_dpkg() {
        eprintln!("no dpkg on this machine (not Debian): nothing to resolve the libraries to");
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let trace = dir.path().join("trace");
    std::fs::create_dir(&trace).unwrap();
    std::fs::write(dir.path().join("scene.toml"), SCENE).unwrap();
    let render = [
        "render",
        "scene.toml",
        "--mesh",
        "default",
        "-o",
        "r.png",
        "--validate",
    ];
    traced(dir.path(), &trace, None, &render);
    let x = Xvfb::start();
    let view = [
        "view",
        "scene.toml",
        "--frames",
        "2",
        "--screenshot",
        "v.png",
        "--validate",
    ];
    traced(dir.path(), &trace, Some(&x.display), &view);

    let objects = mapped_objects(&trace);
    let libraries: BTreeMap<String, Option<String>> =
        objects.iter().map(|o| (o.clone(), owner(o))).collect();
    eprintln!("{} objects mapped:", libraries.len());
    for (lib, pkg) in &libraries {
        eprintln!("  {lib}  ({})", pkg.as_deref().unwrap_or("no package"));
    }
    // What the window code dlopens, the Vulkan loader and what it dlopens were all traced.
    for soname in [
        "libX11.so.6",
        "libXcursor.so.1",
        "libXi.so.6",
        "libxkbcommon-x11.so.0",
        "libvulkan.so.1",
        "libvulkan_lvp.so",
        "libVkLayer_khronos_validation.so",
    ] {
        assert!(
            objects.iter().any(|o| o.ends_with(&format!("/{soname}"))),
            "{soname} was not seen in the linker's trace"
        );
    }

    let installed = Installed::read();
    let listed = setup_packages();
    let gaps = missing(&libraries, &installed, &listed);
    assert!(
        gaps.is_empty(),
        "libraries setup.sh does not provide:\n{}",
        gaps.join("\n")
    );

    // The check can fail: without one of the window packages it names that package's library.
    for (package, soname) in [
        ("libxcursor1", "libXcursor.so.1"),
        ("libxi6", "libXi.so.6"),
        ("libxkbcommon-x11-0", "libxkbcommon-x11.so.0"),
    ] {
        let fewer: Vec<String> = listed.iter().filter(|p| *p != package).cloned().collect();
        let gaps = missing(&libraries, &installed, &fewer);
        assert!(
            gaps.iter()
                .any(|g| g.contains(soname) && g.contains(package)),
            "without {package}: {gaps:?}"
        );
    }
}
