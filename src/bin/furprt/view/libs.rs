//! The shared libraries the window code opens with `dlopen` at run time, each with the Debian
//! package that ships it. winit's X11 back end opens them lazily and reports a missing one as
//! "failed to load one of xlib's shared libraries" (or panics, for libxkbcommon-x11), so the
//! viewer opens each of them first and names the one that is missing. tools/setup.sh installs
//! every package here; tests/runtime_libs.rs checks that against what the binary really maps.

/// `(soname, Debian package, who opens it)`, from the sources of the crates that open them.
pub const WINDOW_LIBRARIES: &[(&str, &str, &str)] = &[
    ("libX11.so.6", "libx11-6", "x11-dl's Xlib (winit)"),
    ("libXcursor.so.1", "libxcursor1", "x11-dl's Xcursor (winit)"),
    (
        "libX11-xcb.so.1",
        "libx11-xcb1",
        "x11-dl's Xlib_xcb (winit)",
    ),
    ("libXi.so.6", "libxi6", "x11-dl's XInput2 (winit)"),
    ("libxcb.so.1", "libxcb1", "x11rb's dl-libxcb (winit)"),
    ("libxkbcommon.so.0", "libxkbcommon0", "xkbcommon-dl (winit)"),
    (
        "libxkbcommon-x11.so.0",
        "libxkbcommon-x11-0",
        "xkbcommon-dl's x11 (winit)",
    ),
];

/// The first of `libraries` that cannot be opened, as one line naming it and its package.
pub fn first_missing(libraries: &[(&str, &str, &str)]) -> Option<String> {
    libraries.iter().find_map(|&(soname, package, who)| {
        // SAFETY: these are the system's own X11 libraries, which winit opens the same way a
        // moment later; their initialisers have no preconditions. The handle is closed at once.
        match unsafe { libloading::Library::new(soname) } {
            Ok(_) => None,
            Err(_) => Some(format!(
                "the window library {soname} ({who}) is not installed; Debian: apt-get install \
                 {package} (tools/setup.sh installs every window library)"
            )),
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_missing_library_is_named_with_its_package() {
        let table = [
            ("libc.so.6", "libc6", "the C library"),
            ("libfurprt-absent.so.9", "furprt-absent9", "this test"),
        ];
        let line = first_missing(&table).expect("the absent library is reported");
        assert!(line.contains("libfurprt-absent.so.9"), "{line}");
        assert!(line.contains("apt-get install furprt-absent9"), "{line}");
        assert!(!line.contains('\n'), "one line: {line}");
        assert_eq!(first_missing(&table[..1]), None);
    }

    /// Each package named here ships its library (Debian's own database, where there is one).
    #[test]
    fn each_library_is_in_the_package_named_for_it() {
        if std::process::Command::new("dpkg")
            .arg("--version")
            .output()
            .is_err()
        {
            eprintln!("no dpkg on this machine: the package names are not checked");
            return;
        }
        for &(soname, package, _) in WINDOW_LIBRARIES {
            let out = std::process::Command::new("dpkg")
                .args(["-S", &format!("*/{soname}")])
                .output()
                .unwrap();
            let text = String::from_utf8_lossy(&out.stdout);
            let owners: Vec<&str> = text
                .lines()
                .filter_map(|l| l.split_once(": ").map(|(p, _)| p))
                .flat_map(|p| p.split(", "))
                .map(|p| p.split(':').next().unwrap())
                .collect();
            assert!(
                owners.contains(&package),
                "{soname}: dpkg says {owners:?}, the table says {package}"
            );
        }
    }
}
