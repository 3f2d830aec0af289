//! `tipiano corpus plan`: the fingering planner against expert fingerings (Beringer's studies in
//! PIG format, `tests/fixtures/beringer/`, see `tests/fixtures/NOTICE.md`).

use crate::common::{stderr, stdout, tipiano};
use std::path::PathBuf;

fn beringer() -> Vec<PathBuf> {
    pig_files("tests/fixtures/beringer")
}

/// The PIG files (`*.txt`) of the repository's folder `dir`, sorted.
fn pig_files(dir: &str) -> Vec<PathBuf> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(dir);
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "txt"))
        .collect();
    files.sort();
    files
}

/// `tipiano corpus plan --json --pig FILES… extra…`, which must succeed.
fn plan(files: &[PathBuf], extra: &[&str]) -> serde_json::Value {
    let mut args = vec!["corpus".to_string(), "plan".into(), "--json".into()];
    args.extend(extra.iter().map(|a| a.to_string()));
    args.push("--pig".into());
    args.extend(files.iter().map(|f| f.display().to_string()));
    let out = tipiano(&args.iter().map(String::as_str).collect::<Vec<_>>());
    assert!(out.status.success(), "{}", stderr(&out));
    serde_json::from_slice(&out.stdout).unwrap()
}

#[test]
fn the_planner_agrees_with_beringer_about_as_often_as_published_models_agree_with_pig() {
    let files = beringer();
    assert_eq!(files.len(), 34);
    let v = &plan(&files, &["--method", "planner"])["planner"];
    assert_eq!(v["overall"]["notes"], 3276);
    let rate = v["overall"]["rate"].as_f64().unwrap();
    // 81.5 % measured, the same leave-one-file-out (fingering/README.md); published PIG models
    // reach 64–68 % on other music; a planner that ignored the music would sit near 20 %.
    assert!((0.8..0.9).contains(&rate), "overall match rate {rate}");
    // The E major scale (thumb on E and A / B) is the textbook case the planner must get.
    let e_major = v["files"]
        .as_array()
        .unwrap()
        .iter()
        .find(|f| {
            f["file"]
                .as_str()
                .unwrap()
                .ends_with("scales_e_major_fingering.txt")
        })
        .unwrap();
    assert!(e_major["rate"].as_f64().unwrap() > 0.85, "{e_major}");
    // Beringer's studies are played one note at a time: nothing to repair.
    assert_eq!(v["repair"]["changed"], 0);
}

#[test]
fn the_published_argnn_fingers_beringer_as_its_authors_code_does() {
    // 2826 of 3276 notes (86.3 %: right 1452 of 1638, left 1374 of 1638), as the reference's
    // own modules and PyTorch finger them (`python -m train.argnn --reference …`).
    let v = plan(&beringer(), &["--method", "argnn", "--method", "auto"]);
    let argnn = &v["argnn"]["overall"];
    assert_eq!(argnn["notes"], 3276);
    let rate = argnn["rate"].as_f64().unwrap();
    assert!((rate - 0.863).abs() <= 0.005, "ArGNN on Beringer: {rate}");
    assert_eq!(argnn["right"]["matched"], 1452);
    assert_eq!(argnn["left"]["matched"], 1374);
    // auto (the network's search with what the hand pays in passage work) keeps what the
    // network knows: chosen on studies of our own, it is not a point below it here (90.6 %).
    let auto = v["auto"]["overall"]["rate"].as_f64().unwrap();
    assert!(auto >= rate - 0.01, "auto {auto} against ArGNN {rate}");
}

#[test]
fn auto_fingers_the_development_set_better_than_either_of_its_parts() {
    // The studies `auto` was chosen on (bench/fingering_dev/: arpeggios of every kind, Hanon's
    // first exercise, chromatic scales, figures played in one place and harmonic minor scales,
    // with the fingerings piano methods teach): the network alone matches 67.8 % of them, the
    // planner 63.3 %, auto 99.0 % (fingering/README.md; before a scale set out from a black
    // key on its pattern's fingers, 98.8 %; before the way back took the way out's fingers,
    // 98.5 %; without the minor scales, 99.5 %, 99.4 % before; before the broken
    // triads played once, 94.7 %; before the seventh and eighth rounds, 92.6 %; before the
    // chromatic and Alberti rules, 80.2 %; before the rules of the hand's position, 74.1 %).
    let files = pig_files("bench/fingering_dev");
    assert_eq!(files.len(), 66);
    let v = plan(
        &files,
        &[
            "--method", "auto", "--method", "argnn", "--method", "planner",
        ],
    );
    let rate = |m: &str| v[m]["overall"]["rate"].as_f64().unwrap();
    assert!(rate("auto") > rate("argnn") + 0.1, "{v}");
    assert!(rate("auto") > rate("planner") + 0.1, "{v}");
    // The chromatic scales: the network plays them as diatonic ones (53.8 %); auto takes the
    // third finger on the black keys, as piano methods teach (99.7 %).
    // The match rate of method `m` on the files whose names start with one of `kinds`, and
    // their notes.
    let part = |m: &str, kinds: &[&str]| {
        let mut matched = 0;
        let mut notes = 0;
        for file in v[m]["files"].as_array().unwrap() {
            let name = file["file"].as_str().unwrap().rsplit('/').next().unwrap();
            if kinds.iter().any(|k| name.starts_with(k)) {
                for hand in ["left", "right"] {
                    matched += file[hand]["matched"].as_u64().unwrap();
                    notes += file[hand]["notes"].as_u64().unwrap();
                }
            }
        }
        (matched as f64 / notes as f64, notes)
    };
    let chromatic = |m| part(m, &["chromatic_"]);
    assert_eq!(chromatic("auto").1, 4 * 98);
    let (auto, argnn) = (chromatic("auto").0, chromatic("argnn").0);
    assert!(auto > argnn + 0.3, "chromatic: auto {auto}, ArGNN {argnn}");
    // Figures a hand plays without moving (five-finger positions, triads solid and broken,
    // Alberti bass): the network, used to scales, crosses its thumb under for nothing and
    // plays every inversion as the root position (61.9 %); auto keeps the hand in place
    // (99.6 %; 91.9 % before the ninth round took up the broken triads played once).
    let in_place = |m| part(m, &["five_finger_", "solid_", "broken_triads", "alberti_"]);
    assert_eq!(in_place("auto").1, 2976);
    let (auto, argnn) = (in_place("auto").0, in_place("argnn").0);
    assert!(auto > argnn + 0.33, "in place: auto {auto}, ArGNN {argnn}");
    // Harmonic minor scales, whose pattern the network knows best of all (88.9 %): auto keeps
    // it, fingers each key alike both ways and keeps the thumb off a black key it would set out
    // on (95.4 %; 94.3 % before the last, 92.4 % before either).
    let minor = |m| part(m, &["scale_"]);
    assert_eq!(minor("auto").1, 12 * 58);
    let (auto, argnn) = (minor("auto").0, minor("argnn").0);
    assert!(
        auto > argnn + 0.03,
        "minor scales: auto {auto}, ArGNN {argnn}"
    );
}

#[test]
fn auto_keeps_its_fingering_over_runs_twice_as_long() {
    // The development set's first two parts' arpeggios over four octaves (bench/fingering_dev/
    // four_octaves/, the same fingerings) against the same figures over two: auto 99.6 % over
    // four, 99.3 % over two (99.5 and 99.1 % before the way back took the way out's fingers),
    // ArGNN alone 58.8 % over four. Before the octave's fingering was
    // charged, 97.2 % over four octaves (the left hand went a note off for whole runs of
    // sevenths and of F♯ major); before the seventh round's rules, 85.7 % (fingering/README.md,
    // the seventh and eighth rounds).
    let dev = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("bench/fingering_dev");
    let long = pig_files("bench/fingering_dev/four_octaves");
    assert_eq!(long.len(), 44);
    let short: Vec<PathBuf> = long
        .iter()
        .map(|f| dev.join(f.file_name().unwrap()))
        .collect();
    let four = plan(&long, &["--method", "auto", "--method", "argnn"]);
    let two = plan(&short, &["--method", "auto"]);
    let rate = |v: &serde_json::Value, m: &str| v[m]["overall"]["rate"].as_f64().unwrap();
    assert_eq!(four["auto"]["overall"]["notes"], 2360);
    let (long_auto, short_auto) = (rate(&four, "auto"), rate(&two, "auto"));
    assert!(
        long_auto >= short_auto - 0.02,
        "four octaves {long_auto}, two {short_auto}"
    );
    assert!(long_auto > rate(&four, "argnn") + 0.3, "{four}");
}

#[test]
fn auto_fingers_exercises_put_in_one_file_as_it_fingers_each_alone() {
    // Sixteen of the development set's arpeggios, five files of them one after another
    // (bench/fingering_dev/in_one_file/, each exercise's last note held four beats as
    // Beringer's studies hold theirs): auto 98.7 % there, 99.4 % on the sixteen files alone
    // (98.5 and 98.9 % before the way back took the way out's fingers);
    // before it searched each exercise alone too, 71.4 %. ArGNN alone, carrying one exercise
    // into the next, 36.9 % in one file, 62.7 % alone (fingering/README.md, the tenth round).
    let dev = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("bench/fingering_dev");
    let together = pig_files("bench/fingering_dev/in_one_file");
    assert_eq!(together.len(), 5);
    let keys = "c_major c_major_inversion_1 c_major_inversion_2 a_minor a_minor_inversion_1 \
                a_minor_inversion_2 g7 c7 d7 f7 eb_major ab_major db_major c_dim7 d_dim7 e_dim7";
    let apart: Vec<PathBuf> = keys
        .split_whitespace()
        .map(|k| dev.join(format!("arpeggio_{k}.txt")))
        .collect();
    let one = plan(&together, &["--method", "auto", "--method", "argnn"]);
    let alone = plan(&apart, &["--method", "auto", "--method", "argnn"]);
    let rate = |v: &serde_json::Value, m: &str| v[m]["overall"]["rate"].as_f64().unwrap();
    assert_eq!(one["auto"]["overall"]["notes"], 472);
    assert_eq!(alone["auto"]["overall"]["notes"], 472);
    let (in_one, apart) = (rate(&one, "auto"), rate(&alone, "auto"));
    assert!(
        in_one >= apart - 0.01,
        "in one file {in_one}, apart {apart}"
    );
    // The network alone does carry one exercise into the next, so the test can fail.
    assert!(
        rate(&one, "argnn") < rate(&alone, "argnn") - 0.2,
        "{one} {alone}"
    );
}

#[test]
fn the_methods_are_reported_side_by_side() {
    let files = &beringer()[..2];
    let args: Vec<String> = [
        "corpus", "plan", "--method", "planner", "--method", "argnn", "--pig",
    ]
    .iter()
    .map(|a| a.to_string())
    .chain(files.iter().map(|f| f.display().to_string()))
    .collect();
    let out = tipiano(&args.iter().map(String::as_str).collect::<Vec<_>>());
    assert!(out.status.success(), "{}", stderr(&out));
    let table = stdout(&out);
    let lines: Vec<&str> = table.lines().collect();
    // One header naming both methods, one row per file with six rates, one overall row.
    assert!(
        lines[0].contains("planner") && lines[0].contains("argnn"),
        "{table}"
    );
    let overall = lines.iter().find(|l| l.starts_with("overall")).unwrap();
    assert_eq!(overall.split_whitespace().count(), 2 + 6, "{overall}");
    assert!(table.contains("64–68 %"), "{table}");
    for m in ["planner:", "argnn:"] {
        assert!(table.lines().any(|l| l.starts_with(m)), "{table}");
    }
    // A file of one hand only: the other hand has nothing to match, and says so.
    let dir = tempfile::tempdir().unwrap();
    let right_only = dir.path().join("right.txt");
    std::fs::write(
        &right_only,
        "//Version: PianoFingering_v170101\n0\t0.0\t0.5\tC4\t64\t80\t0\t1\n1\t0.5\t1.0\tD4\t64\t80\t0\t2\n",
    )
    .unwrap();
    let v = plan(&[right_only], &["--method", "argnn"]);
    let file = &v["argnn"]["files"][0];
    assert_eq!(file["left"]["notes"], 0);
    assert_eq!(file["right"]["notes"], 2);
}

#[test]
fn a_bad_pig_line_names_file_line_and_field() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bad.txt");
    std::fs::write(&path, "//Version: PianoFingering_v170101\n0\t0.0\t0.5\tC4\t64\t80\t0\t1\n1\t0.5\t1.0\tD4\t64\t80\t0\t7\n").unwrap();
    let out = tipiano(&["corpus", "plan", "--pig", path.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(1));
    let message = stderr(&out);
    assert!(
        message.contains("bad.txt") && message.contains("line 3") && message.contains("`finger`"),
        "{message}"
    );
    let missing = tipiano(&[
        "corpus",
        "plan",
        "--pig",
        dir.path().join("none.txt").to_str().unwrap(),
    ]);
    assert_eq!(missing.status.code(), Some(1));
    assert!(stderr(&missing).contains("none.txt"));
}

fn performance(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/performances")
        .join(name)
}

/// `corpus hands --json` on `files`: the overall rate and each file's.
fn hands_rates(files: &[PathBuf]) -> (f64, Vec<f64>) {
    let mut args = vec!["corpus".to_string(), "hands".into(), "--json".into()];
    args.extend(files.iter().map(|f| f.display().to_string()));
    let out = tipiano(&args.iter().map(String::as_str).collect::<Vec<_>>());
    assert!(out.status.success(), "{}", stderr(&out));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let rate = |r: &serde_json::Value| r["rate"].as_f64().unwrap();
    let files = v["files"].as_array().unwrap().iter().map(rate).collect();
    (rate(&v["overall"]), files)
}

#[test]
fn hands_are_assigned_as_the_pianist_and_the_editor_played_them() {
    // The one-track Mozart performance is the hand-labelled one without its track names:
    // every note the same (onset, key), so scoring the labelled file scores the raw one.
    let notes = |name: &str| -> Vec<(i64, u8)> {
        let mut n: Vec<_> = import::midi::read(&performance(name))
            .unwrap()
            .notes
            .iter()
            .map(|n| ((n.onset_s * 1000.0).round() as i64, n.key.midi()))
            .collect();
        n.sort();
        n
    };
    assert_eq!(
        notes("mozart_k265_var1_raw.mid"),
        notes("mozart_k265_var1_hands.mid")
    );
    let (mozart, _) = hands_rates(&[performance("mozart_k265_var1_hands.mid")]);
    assert!(mozart >= 0.95, "Mozart K.265: {mozart}");
    let (beringer, per_file) = hands_rates(&beringer());
    assert!(beringer >= 0.95, "Beringer's studies: {beringer}");
    assert!(per_file.iter().all(|&r| r > 0.8), "{per_file:?}");
    // Für Elise is not a goal: a left-hand arpeggio climbing into the right hand's range.
    let (elise, _) = hands_rates(&[performance("fuer_elise_hands.mid")]);
    assert!(elise > 0.9, "Für Elise: {elise}");

    let raw = performance("mozart_k265_var1_raw.mid");
    let out = tipiano(&["corpus", "hands", raw.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(1));
    let err = stderr(&out);
    assert!(
        err.contains("mozart_k265_var1_raw.mid") && err.contains("named for no hand"),
        "{err}"
    );
}
