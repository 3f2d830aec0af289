//! The one quantile of every printed figure (`metrics calibrate`, the prior's quartiles) agrees
//! with numpy's default, `numpy.quantile(…, method="linear")`.

use data_schema::quantile::quantile;

#[test]
fn quantiles_agree_with_numpy_on_tip_height_like_samples() {
    let Some(python) = crate::common::python_with(&["numpy"]) else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    // Samples shaped like tip heights at onsets (mm): a seeded spread around −4 mm with
    // repeated values (capture quantises), of sizes that put the ranks between samples, on
    // them, and at the ends.
    let mut state = 0x2545_f491_4f6c_dd1du64;
    let mut next = || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    let qs = [0.0, 0.05, 0.25, 0.5, 0.75, 0.95, 1.0, 0.333];
    for n in [1usize, 2, 7, 100, 1001] {
        let mut values: Vec<f64> = (0..n)
            .map(|_| (((next() - 0.5) * 40.0 - 4.0) * 8.0).round() / 8.0)
            .collect();
        let path = dir.path().join(format!("heights-{n}.txt"));
        let text: String = values.iter().map(|v| format!("{v:?}\n")).collect();
        std::fs::write(&path, text).unwrap();
        values.sort_by(f64::total_cmp);
        let args: Vec<String> = qs.iter().map(|q| q.to_string()).collect();
        let mut argv: Vec<&std::ffi::OsStr> = vec![path.as_os_str()];
        argv.extend(args.iter().map(|a| std::ffi::OsStr::new(a.as_str())));
        let numpy = crate::common::run_python(&python, "tests/quantile_numpy.py", &argv);
        for (q, line) in qs.iter().zip(numpy.lines()) {
            let theirs: f64 = line.parse().unwrap();
            let ours = quantile(&values, *q).unwrap();
            assert!(
                (ours - theirs).abs() <= 1e-12 * theirs.abs().max(1.0),
                "n {n}, q {q}: ours {ours}, numpy {theirs}"
            );
        }
    }
}
