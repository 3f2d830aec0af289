//! `tipiano prior build` agrees with the pandas group-by baseline (bench/prior_pandas.py) on
//! every measured entry: the same entries, n, means, standard deviations and quartiles.

use crate::common::{stderr, tipiano};

#[test]
fn the_prior_matches_pandas_groupby_quantiles() {
    let Some(python) = crate::common::python_with(&["pandas", "numpy", "pyarrow"]) else {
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
    let pandas = crate::common::run_python(&python, "bench/prior_pandas.py", &[root.as_os_str()]);
    let json = dir.path().join("pandas.json");
    std::fs::write(&json, pandas).unwrap();
    let prior = root.join("prior.parquet");
    crate::common::run_python(
        &python,
        "bench/prior_compare.py",
        &[prior.as_os_str(), json.as_os_str()],
    );
}
