//! The README's Quick start and CI stay in step, and the pictures it shows exist.

fn quick_start_commands() -> Vec<String> {
    let readme =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/README.md")).unwrap();
    let start = readme
        .find("## Quick start")
        .expect("README has a Quick start");
    let rest = &readme[start..];
    let end = rest[3..].find("\n## ").map_or(rest.len(), |i| i + 3);
    let section = &rest[..end];
    let mut cmds = vec![];
    let mut in_block = false;
    for line in section.lines() {
        if line.starts_with("```") {
            in_block = !in_block;
            continue;
        }
        if in_block && !line.trim().is_empty() {
            cmds.push(line.trim().to_string());
        }
    }
    cmds
}

#[test]
fn quick_start_has_two_commands_and_ci_runs_the_second() {
    let cmds = quick_start_commands();
    assert_eq!(cmds.len(), 2, "{cmds:?}");
    assert!(
        cmds.iter()
            .all(|c| c.starts_with("bash tools/setup.sh && ")),
        "{cmds:?}"
    );
    let ci = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/.ci/run")).unwrap();
    let last = ci.lines().rfind(|l| !l.trim().is_empty()).unwrap().trim();
    assert_eq!(last, cmds[1]);
}

#[test]
fn pictures_in_the_readme_exist() {
    let root = env!("CARGO_MANIFEST_DIR");
    let readme = std::fs::read_to_string(format!("{root}/README.md")).unwrap();
    for part in readme.split("](").skip(1) {
        let target = part.split(')').next().unwrap();
        if target.ends_with(".png") {
            assert!(
                std::path::Path::new(&format!("{root}/{target}")).exists(),
                "{target}"
            );
        }
    }
}

#[test]
fn the_readme_scene_parses_and_the_readme_stays_small() {
    let root = env!("CARGO_MANIFEST_DIR");
    let readme = std::fs::read_to_string(format!("{root}/README.md")).unwrap();
    assert!(
        readme.len() <= 12 * 1024,
        "README is {} bytes",
        readme.len()
    );
    let start = readme.find("```toml\n").expect("README shows a scene") + 8;
    let end = start + readme[start..].find("```").unwrap();
    let scene = furprt::Scene::from_toml(&readme[start..end], "README").unwrap();
    assert_eq!(scene.bake.bands, 6);
    assert_eq!(
        furprt::transfer::layers_per_shell(scene.num_coeffs()),
        9,
        "the comment's layer count"
    );
}

#[test]
fn every_docs_page_the_readme_links_exists() {
    let root = env!("CARGO_MANIFEST_DIR");
    let readme = std::fs::read_to_string(format!("{root}/README.md")).unwrap();
    let mut pages = 0;
    for part in readme.split("](").skip(1) {
        let target = part.split(')').next().unwrap();
        if target.starts_with("docs/") && target.ends_with(".md") {
            assert!(
                std::path::Path::new(&format!("{root}/{target}")).exists(),
                "{target}"
            );
            pages += 1;
        }
    }
    assert!(pages >= 10, "{pages} docs pages linked");
}

#[test]
fn every_relative_link_in_docs_resolves() {
    let root = env!("CARGO_MANIFEST_DIR");
    let docs = std::path::Path::new(root).join("docs");
    let mut links = 0;
    for entry in std::fs::read_dir(&docs).unwrap().flatten() {
        let page = entry.path();
        if page.extension().is_none_or(|e| e != "md") {
            continue;
        }
        let text = std::fs::read_to_string(&page).unwrap();
        for part in text.split("](").skip(1) {
            let target = part.split(')').next().unwrap().split('#').next().unwrap();
            if target.is_empty() || target.contains("://") || target.contains(' ') {
                continue;
            }
            assert!(
                docs.join(target).exists(),
                "{}: {target} does not exist",
                page.display()
            );
            links += 1;
        }
    }
    assert!(links >= 20, "{links} links checked");
}
