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

/// README.md and every Markdown file in docs/.
fn doc_files() -> Vec<std::path::PathBuf> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut docs = vec![root.join("README.md")];
    if let Ok(dir) = std::fs::read_dir(root.join("docs")) {
        docs.extend(
            dir.filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| p.extension().is_some_and(|x| x == "md")),
        );
    }
    docs
}

#[test]
fn every_ron_snippet_in_the_docs_is_a_valid_scene() {
    let docs = doc_files();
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

/// Scene values the docs give as alternatives in comments (`// or Fixed(…)`, `// also
/// SetInertia(12.0), …`) parse as what they stand for: one once read `Sines([(…), (…), (…)])`,
/// which the parser refuses (it takes `Sines((…), (…), (…))`). Elided ones (`Rapier(..)`) are
/// left out.
#[test]
fn every_alternative_in_a_snippets_comments_parses() {
    use omnibot::scene::{
        ActionSpec, ControllerSpec, EstimatorSpec, FrictionSpec, PlantSpec, ReferenceSpec,
        ScriptSpec, SensorSpec,
    };
    const NAMES: &[&str] = &[
        "Adaptive",
        "Fixed",
        "VoltageScript",
        "Sines",
        "Piecewise",
        "Pose",
        "Path",
        "Line",
        "Ellipse",
        "FigureEight",
        "Goal",
        "Encoders",
        "Constant",
        "Coulomb",
        "SetMass",
        "SetInertia",
        "AddPayload",
        "SetFriction",
        "Push",
        "NewGoal",
        "NewPath",
        "Rapier",
        "Analytic",
        "Composite",
    ];
    let options = omnibot::scene::ron_options();
    fn parses<T: serde::de::DeserializeOwned>(o: &ron::Options, s: &str) -> bool {
        o.from_str::<T>(s).is_ok()
    }
    let docs = doc_files();
    let mut count = 0;
    for doc in docs {
        let text = std::fs::read_to_string(&doc).unwrap();
        for (line, block) in ron_blocks(&text) {
            // The comments of the block, one string, with where each line starts.
            let mut comments = String::new();
            let mut starts = Vec::new();
            for (k, l) in block.lines().enumerate() {
                if let Some(c) = l.split_once("//").map(|(_, c)| c) {
                    starts.push((comments.len(), line + k));
                    comments.push_str(c);
                    comments.push(' ');
                }
            }
            let bytes = comments.as_bytes();
            let mut i = 0;
            while i < bytes.len() {
                let at_word = i == 0 || !bytes[i - 1].is_ascii_alphanumeric();
                let name = NAMES
                    .iter()
                    .find(|n| at_word && bytes[i..].starts_with(format!("{n}(").as_bytes()));
                let Some(name) = name else {
                    i += 1;
                    continue;
                };
                // The balanced expression from the name on (across comment lines).
                let (mut depth, mut end) = (0, None);
                for (j, b) in bytes.iter().enumerate().skip(i + name.len()) {
                    match b {
                        b'(' | b'[' => depth += 1,
                        b')' | b']' => {
                            depth -= 1;
                            if depth == 0 {
                                end = Some(j + 1);
                                break;
                            }
                        }
                        _ => {}
                    }
                }
                let at = starts
                    .iter()
                    .rev()
                    .find(|(s, _)| *s <= i)
                    .map_or(line, |s| s.1);
                let end =
                    end.unwrap_or_else(|| panic!("{}:{at}: unbalanced {name}(", doc.display()));
                let expr = &comments[i..end];
                // `Rapier(..)`, `[(…), ..]`: elided on purpose, shown in full elsewhere.
                if expr.contains("..") {
                    i = end;
                    continue;
                }
                let ok = parses::<ControllerSpec>(&options, expr)
                    || parses::<ReferenceSpec>(&options, expr)
                    || parses::<SensorSpec>(&options, expr)
                    || parses::<FrictionSpec>(&options, expr)
                    || parses::<ActionSpec>(&options, expr)
                    || parses::<PlantSpec>(&options, expr)
                    || parses::<EstimatorSpec>(&options, expr)
                    || parses::<ScriptSpec>(&options, expr);
                assert!(ok, "{}:{at}: `{expr}` does not parse", doc.display());
                count += 1;
                i = end;
            }
        }
    }
    assert!(count >= 10, "only {count} alternatives found");
}
