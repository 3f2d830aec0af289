//! `tipiano prior build` agrees with the pandas group-by baseline (bench/prior_pandas.py) on
//! every measured entry: the same entries, n, means, standard deviations and quartiles.

mod common;

use common::{stderr, tipiano};
use std::process::Command;

#[test]
fn the_prior_matches_pandas_groupby_quantiles() {
    let Some(python) = common::python_with(&["pandas", "numpy", "pyarrow"]) else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path().join("sim");
    let r = root.to_str().unwrap();
    for args in [
        vec![
            "corpus", "generate", "--out", r, "--pieces", "6", "--seed", "2",
        ],
        vec!["annot", "extract", "--dataset", r],
        vec!["split", "--dataset", r],
        vec!["prior", "build", "--dataset", r],
    ] {
        let out = tipiano(&args);
        assert!(out.status.success(), "{args:?}: {}", stderr(&out));
    }
    let bench = concat!(env!("CARGO_MANIFEST_DIR"), "/bench");
    let out = Command::new(&python)
        .arg(format!("{bench}/prior_pandas.py"))
        .arg(&root)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let json = dir.path().join("pandas.json");
    std::fs::write(&json, &out.stdout).unwrap();
    let compare = Command::new(&python)
        .arg(format!("{bench}/prior_compare.py"))
        .arg(root.join("prior.parquet"))
        .arg(&json)
        .output()
        .unwrap();
    assert!(
        compare.status.success(),
        "{}{}",
        String::from_utf8_lossy(&compare.stdout),
        String::from_utf8_lossy(&compare.stderr)
    );
}
