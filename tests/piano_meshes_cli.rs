//! FürElise's key meshes as Blender wrote them: the generated fixture that has every property
//! measured on the real files (`tests/fixtures/furelise/make_blender_meshes.py`) is read by every
//! reader of key meshes, reports the real piano's dimensions, and scores key contact; what is
//! really unusable is refused by name.

use crate::common::{assert_fails, copy_dir, stderr, stdout, tipiano};
use data_schema::Key;
use data_schema::mesh::KeyMesh;
use std::path::{Path, PathBuf};

fn fixture(path: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/furelise")
        .join(path)
}

fn json(args: &[&str]) -> serde_json::Value {
    let out = tipiano(args);
    assert!(out.status.success(), "{args:?}: {}", stderr(&out));
    serde_json::from_slice(&out.stdout).expect("JSON on stdout")
}

#[test]
fn the_fixture_is_what_blender_writes() {
    let dir = fixture("blender_meshes");
    let (mut open, mut big_ngons, mut concave) = (0, 0, 0);
    for key in Key::all() {
        let path = dir.join(format!("{}.obj", key.index()));
        let text = std::fs::read_to_string(&path).unwrap();
        assert!(text.starts_with("# Blender 4.1.1\n"), "{key}");
        for line in [
            format!("mtllib {}.mtl", key.index()),
            format!("o Key.{:03}", key.index()),
        ] {
            assert!(text.contains(&line), "{key}: {line}");
        }
        for start in ["vt ", "vn ", "s 0", "s 1", "usemtl "] {
            assert!(text.lines().any(|l| l.starts_with(start)), "{key}: {start}");
        }
        assert!(dir.join(format!("{}.mtl", key.index())).is_file());
        // Faces as `v/vt/vn`; the sides n-gons of 12 or 13 corners.
        for face in text.lines().filter(|l| l.starts_with("f ")) {
            let corners: Vec<&str> = face.split_whitespace().skip(1).collect();
            assert!(corners.iter().all(|c| c.split('/').count() == 3), "{face}");
            if corners.len() >= 12 {
                big_ngons += 1;
                assert!(corners.len() <= 13, "{face}");
            }
        }
        // T-junctions: a face's edge that no face runs the other way.
        let mut edges = std::collections::HashSet::new();
        for face in text.lines().filter_map(|l| l.strip_prefix("f ")) {
            let v: Vec<u32> = face
                .split_whitespace()
                .map(|c| c.split('/').next().unwrap().parse().unwrap())
                .collect();
            for k in 0..v.len() {
                edges.insert((v[k], v[(k + 1) % v.len()]));
            }
        }
        open += usize::from(edges.iter().any(|&(a, b)| !edges.contains(&(b, a))));
        let mesh = KeyMesh::from_obj(key, &text, &path).unwrap();
        // A non-convex side: its triangles cover less than its convex hull in the wall plane.
        let walls = mesh
            .triangles
            .iter()
            .filter(|t| {
                let [a, b, c] = t.map(|i| mesh.vertices[i as usize]);
                (b - a).cross(c - a).normalize().y.abs() > 0.99
            })
            .count();
        concave += usize::from(walls > 10 && !key.is_black());
    }
    assert_eq!(
        open, 52,
        "meshes with T-junctions (edges without a partner)"
    );
    assert_eq!(big_ngons, 2 * 88, "two 12- or 13-gon sides per key");
    assert!(
        concave > 40,
        "{concave} white keys with many wall triangles"
    );
}

#[test]
fn piano_info_reports_the_real_pianos_dimensions() {
    let dir = fixture("blender_meshes");
    let rows = json(&["piano", "info", "--mesh", dir.to_str().unwrap(), "--json"]);
    let rows = rows.as_array().unwrap();
    let f = |row: &serde_json::Value, field: &str| row[field].as_f64().unwrap();
    let near = |value: f64, wanted: f64, what: &str| {
        assert!(
            (value - wanted).abs() <= 0.5,
            "{what}: {value:.2} mm, wanted {wanted}"
        );
    };
    let (white, black): (Vec<_>, Vec<_>) = rows.iter().partition(|r| r["black"] == false);
    for r in &white {
        near(f(r, "x_min_mm"), -7.5, "white back");
        near(f(r, "x_max_mm"), 147.5, "white front");
        near(
            f(r, "y_max_mm") - f(r, "y_min_mm"),
            22.9,
            "white width at the front",
        );
        near(f(r, "stored_top_z_mm"), -0.8, "white top");
    }
    for r in &black {
        near(f(r, "x_min_mm"), -7.5, "black back");
        near(f(r, "x_max_mm"), 96.5, "black front");
        near(f(r, "y_max_mm") - f(r, "y_min_mm"), 11.4, "black width");
        near(f(r, "top_z_mm"), 10.0, "black top above the white");
    }
    near(f(&rows[0], "y_min_mm"), 1.2, "A0's low edge");
    near(f(&rows[0], "y_max_mm"), 24.1, "A0's high edge");
    near(f(&rows[87], "y_max_mm"), 1229.8, "C8's high edge");
    for pair in white.windows(2) {
        near(
            f(pair[1], "centre_y_mm") - f(pair[0], "centre_y_mm"),
            23.6,
            "white pitch",
        );
    }
    // The text says where the files had the tops.
    let text = stdout(&tipiano(&[
        "piano",
        "info",
        "--mesh",
        dir.to_str().unwrap(),
    ]));
    assert!(text.contains("white key tops were at -0.82 mm"), "{text}");
}

#[test]
fn piano_compare_names_each_keys_difference() {
    let dir = fixture("blender_meshes");
    let d = dir.to_str().unwrap();
    let same = json(&["piano", "compare", d, d, "--json"]);
    assert_eq!(same["largest_white_mm"], 0.0);
    assert_eq!(same["largest_black_mm"], 0.0);
    let report = json(&["piano", "compare", "standard", d, "--json"]);
    let keys = report["keys"].as_array().unwrap();
    assert_eq!(keys.len(), 88);
    // The standard keyboard is FürElise's piano: every key within 0.5 mm of the release's
    // meshes in every figure compared (the fixture is generated from their measured figures).
    for key in keys {
        for field in [
            "x_min_mm",
            "x_max_mm",
            "y_min_mm",
            "y_max_mm",
            "centre_y_mm",
            "top_z_mm",
        ] {
            let difference = key[field].as_f64().unwrap_or(f64::NAN);
            assert!(difference.abs() < 0.5, "{field}: {key}");
        }
    }
    let c4 = &keys[39];
    assert_eq!(c4["name"], "C4");
    assert!(report["largest_white_mm"].as_f64().unwrap() < 0.5);
    assert!(report["largest_black_mm"].as_f64().unwrap() < 0.5);
    assert!((report["z_shift_mm"][1].as_f64().unwrap() - 0.82).abs() < 0.01);
}

#[test]
fn a_release_on_blender_meshes_imports_checks_and_scores_key_contact() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("fe");
    let o = out.to_str().unwrap();
    let release = fixture("blender_release");
    json(&[
        "import",
        "furelise",
        release.to_str().unwrap(),
        "--out",
        o,
        "--period",
        "Romantic",
        "--difficulty",
        "5",
        "--json",
    ]);
    let check = tipiano(&["dataset", "check", o]);
    assert!(check.status.success(), "{}", stderr(&check));
    // Fingertips 3 mm into each sounding key, white and black, in each hand.
    let scored = json(&[
        "metrics",
        "f1",
        "--dataset",
        o,
        "--thresholds",
        "disklavier",
        "--json",
    ]);
    let both = &scored["summary"]["both"];
    assert_eq!(both["f1"], 1.0, "{both}");
    assert!(both["tally"]["tp_truth"].as_u64().unwrap() > 100, "{both}");
}

#[test]
fn what_key_contact_cannot_use_is_refused_by_file_and_reason() {
    let dir = tempfile::tempdir().unwrap();
    let broken = |name: &str, change: &dyn Fn(&Path)| -> std::process::Output {
        let meshes = dir.path().join(name);
        copy_dir(&fixture("blender_meshes"), &meshes);
        change(&meshes);
        tipiano(&["piano", "info", "--mesh", meshes.to_str().unwrap()])
    };
    let rewrite = |meshes: &Path, key: usize, edit: &dyn Fn(String) -> String| {
        let path = meshes.join(format!("{key}.obj"));
        let text = std::fs::read_to_string(&path).unwrap();
        std::fs::write(&path, edit(text)).unwrap();
    };
    // C4's file and C#4's swapped.
    let swapped = broken("swapped", &|m| {
        let (a, b) = (m.join("39.obj"), m.join("40.obj"));
        let tmp = m.join("tmp");
        std::fs::rename(&a, &tmp).unwrap();
        std::fs::rename(&b, &a).unwrap();
        std::fs::rename(&tmp, &b).unwrap();
    });
    assert_fails(&swapped, 1, &["40.obj", "not in key order"]);
    // C4's side without its notch (a 12-gon) removed: its top is open along that side.
    let no_wall = broken("no-wall", &|m| {
        rewrite(m, 39, &|text| {
            let mut removed = false;
            text.lines()
                .filter(|l| {
                    let side = l.starts_with("f ") && l.split_whitespace().count() == 13;
                    let drop = side && !removed;
                    removed |= drop;
                    !drop
                })
                .map(|l| format!("{l}\n"))
                .collect()
        })
    });
    assert_fails(
        &no_wall,
        1,
        &["39.obj", "C4", "its top is open", "no top outline"],
    );
    // No face looking up: every face whose normal points up (file y) taken away.
    let no_top = broken("no-top", &|m| {
        rewrite(m, 12, &|text| {
            let normals: Vec<f64> = text
                .lines()
                .filter_map(|l| l.strip_prefix("vn "))
                .map(|n| n.split_whitespace().nth(1).unwrap().parse().unwrap())
                .collect();
            text.lines()
                .filter(|l| {
                    let Some(face) = l.strip_prefix("f ") else {
                        return true;
                    };
                    let first = face.split_whitespace().next().unwrap();
                    let n: usize = first.rsplit('/').next().unwrap().parse().unwrap();
                    normals[n - 1] <= 0.5
                })
                .map(|l| format!("{l}\n"))
                .collect()
        })
    });
    assert_fails(&no_top, 1, &["12.obj", "no face looks up"]);
    // A coordinate that is not one; a mesh of no extent.
    let nan = broken("nan", &|m| {
        rewrite(m, 5, &|text| text.replacen("v -0.007500", "v nan", 1))
    });
    assert_fails(&nan, 1, &["5.obj", "line 5", "not finite"]);
    let flat = broken("flat", &|m| {
        rewrite(m, 7, &|text| {
            text.lines()
                .map(|l| match l.strip_prefix("v ") {
                    Some(rest) => {
                        let c: Vec<&str> = rest.split_whitespace().collect();
                        format!("v 0.05 {} {}\n", c[1], c[2])
                    }
                    None => format!("{l}\n"),
                })
                .collect()
        })
    });
    assert_fails(&flat, 1, &["7.obj", "no key is that small"]);
}
