//! The documentation stays true: every scene shipped in assets/ and every `ron` block of the README
//! (and of docs/, if any) parses and validates as a scene.

use omnibot::scene::Scene;
use omnibot::sim::{PlantChoice, Sim};
use std::path::Path;

fn ron_blocks(markdown: &str) -> Vec<(usize, String)> {
    let mut blocks = Vec::new();
    let mut current: Option<(usize, String)> = None;
    for (i, line) in markdown.lines().enumerate() {
        match &mut current {
            None if line.trim_start().starts_with("```ron") => {
                current = Some((i + 2, String::new()))
            }
            Some(_) if line.trim_start().starts_with("```") => blocks.extend(current.take()),
            Some((_, text)) => {
                text.push_str(line);
                text.push('\n');
            }
            None => {}
        }
    }
    blocks
}

#[test]
fn every_ron_snippet_in_the_docs_is_a_valid_scene() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut docs = vec![root.join("README.md")];
    if let Ok(dir) = std::fs::read_dir(root.join("docs")) {
        docs.extend(
            dir.filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| p.extension().is_some_and(|x| x == "md")),
        );
    }
    let mut count = 0;
    for doc in docs {
        let text = std::fs::read_to_string(&doc).unwrap();
        for (line, block) in ron_blocks(&text) {
            let name = format!("{}:{line}", doc.display());
            let scene = Scene::parse(&block, &name).unwrap_or_else(|e| panic!("{e}"));
            // Building the run checks what only a built scene can show.
            let choice = match scene.plant {
                omnibot::scene::PlantSpec::Rapier(_) => PlantChoice::Scene,
                _ => PlantChoice::Analytic,
            };
            Sim::new(&scene, choice, Some(0.01)).unwrap_or_else(|e| panic!("{name}: {e}"));
            count += 1;
        }
    }
    assert!(count >= 2, "only {count} RON snippets found");
}

#[test]
fn every_shipped_scene_parses_and_builds() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/scenes");
    let mut count = 0;
    for e in std::fs::read_dir(&dir).unwrap() {
        let path = e.unwrap().path();
        if path.extension().is_some_and(|x| x == "ron") {
            let scene = Scene::load(&path).unwrap_or_else(|e| panic!("{e}"));
            Sim::new(&scene, PlantChoice::Scene, Some(0.01))
                .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
            count += 1;
        }
    }
    assert!(count >= 14, "{count} scenes");
}

#[test]
fn every_shipped_scene_survives_a_round_trip_through_the_sweep_tree() {
    // Sweeps edit scenes as JSON trees; a scene must come back from its tree unchanged.
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/scenes");
    for e in std::fs::read_dir(&dir).unwrap() {
        let path = e.unwrap().path();
        if path.extension().is_some_and(|x| x == "ron") {
            let scene = Scene::load(&path).unwrap();
            let tree = omnibot::sweep::scene_tree(&scene).unwrap();
            let back: Scene = serde_json::from_value(tree.clone())
                .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
            assert_eq!(
                omnibot::sweep::scene_tree(&back).unwrap(),
                tree,
                "{}",
                path.display()
            );
        }
    }
}
