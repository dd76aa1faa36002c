//! Malformed Mitsuba 3 XML scenes through the scene loader: every fixture written as XML (and the hand-written
//! `torus-tilted.xml`), cut short, with bytes flipped, with attribute values replaced by hostile ones and with
//! elements dropped. Each must load as a valid scene or fail with an error that names the file; never a panic.

use msnet_artifacts::report;
use msnet_artifacts::scene::load_scene;
use msnet_artifacts::scene::mitsuba::write_mitsuba;
use msnet_tests::{Tally, all_finite, byte_mutations, rng, temp_dir, workspace_root};
use rand::RngExt;

/// Values an attribute might hold that a loader must survive.
const HOSTILE: [&str; 12] = [
    "nan",
    "inf",
    "-inf",
    "-1",
    "0",
    "1e308",
    "-1e308",
    "",
    "abc",
    "1, 2",
    "$undefined",
    "1e-320",
];

/// Attribute-level mutations: one attribute's value replaced, or one element dropped (its start tag to its end).
fn xml_mutations(text: &str, rng: &mut rand_pcg::Pcg64Mcg, count: usize) -> Vec<(String, String)> {
    let quotes: Vec<usize> = text.match_indices("=\"").map(|(i, _)| i + 2).collect();
    let tags: Vec<usize> = text.match_indices('<').map(|(i, _)| i).collect();
    let mut out = Vec::new();
    for k in 0..count {
        if k % 3 < 2 && !quotes.is_empty() {
            let start = quotes[rng.random_range(0..quotes.len())];
            let end = start + text[start..].find('"').unwrap_or(0);
            let value = HOSTILE[rng.random_range(0..HOSTILE.len())];
            let label = format!("value {:?} -> {value:?}", &text[start..end]);
            out.push((label, format!("{}{value}{}", &text[..start], &text[end..])));
        } else if !tags.is_empty() {
            let start = tags[rng.random_range(0..tags.len())];
            let end = start + text[start..].find('>').map_or(0, |e| e + 1);
            let label = format!("dropped {:?}", &text[start..end]);
            out.push((label, format!("{}{}", &text[..start], &text[end..])));
        }
    }
    out
}

#[test]
fn mitsuba_xml() {
    let mut r = rng(41);
    let scenes = workspace_root().join("fixtures/scenes");
    let dir = temp_dir("mitsuba-xml");
    let mut tally = Tally::new("mitsuba xml");
    let mut sources: Vec<(String, String)> = Vec::new();
    for entry in std::fs::read_dir(&scenes).unwrap() {
        let path = entry.unwrap().path();
        let name = path.file_name().unwrap().to_string_lossy().to_string();
        match path.extension().and_then(|e| e.to_str()) {
            Some("json") => {
                let loaded = load_scene(&path).unwrap();
                // The mutated copies live elsewhere: a mesh is named by its full path.
                let mesh = match &loaded.scene.medium.boundary {
                    msnet_artifacts::scene::Boundary::Mesh { file, .. } => {
                        Some(scenes.join(file).display().to_string())
                    }
                    _ => None,
                };
                sources.push((name, write_mitsuba(&loaded, mesh.as_deref(), 16).unwrap()));
            }
            Some("xml") => {
                let text = std::fs::read_to_string(&path).unwrap();
                let meshes = scenes.join("../meshes").display().to_string();
                sources.push((name, text.replace("../meshes", &meshes)));
            }
            _ => {}
        }
    }
    sources.sort();
    assert!(sources.iter().any(|(n, _)| n.ends_with(".xml")));
    for (i, (name, good)) in sources.iter().enumerate() {
        let mut texts = xml_mutations(good, &mut r, 40);
        for (label, bytes) in byte_mutations(good.as_bytes(), &mut r, 6, 10) {
            texts.push((label, String::from_utf8_lossy(&bytes).to_string()));
        }
        for (j, (label, text)) in texts.iter().enumerate() {
            let label = format!("{name}: {label}");
            let path = dir.join(format!("scene{i}-{j}.xml"));
            std::fs::write(&path, text).unwrap();
            let file = path.display().to_string();
            tally.check(
                &label,
                &[&file],
                || load_scene(&path).map_err(|e| report(&e)),
                |s| {
                    all_finite("sigma_t", &s.medium.sigma_t())?;
                    all_finite("albedo", &s.medium.albedo())?;
                    let _ = msnet_render::RenderScene::new(s);
                    Ok(())
                },
            );
            let _ = std::fs::remove_file(&path);
        }
    }
    std::fs::remove_dir_all(&dir).unwrap();
    tally.finish();
}
