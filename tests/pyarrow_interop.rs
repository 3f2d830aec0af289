//! The tables must be readable by pyarrow (and so pandas and polars) unchanged. This runs
//! `read_with_pyarrow.py` on a dataset written by the library.
//!
//! The interpreter is found by [`crate::common::python_with`]: without pyarrow the test says so and
//! passes, except in CI, which requires it.

#[test]
fn pyarrow_reads_every_table_with_plain_arrow_types() {
    let Some(python) = crate::common::python_with(&["pyarrow"]) else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    crate::common::write_tiny_dataset(dir.path());
    let out = crate::common::run_python(
        &python,
        "tests/read_with_pyarrow.py",
        &[dir.path().as_os_str()],
    );
    eprintln!("{out}");
}
