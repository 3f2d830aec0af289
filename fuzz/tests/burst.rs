//! The short seeded burst CI runs on every reader of untrusted bytes (the long runs are
//! `bench/fuzz_bench.sh`): no input may panic or take longer than a second.

#[test]
fn every_reader_survives_ten_thousand_mutated_inputs() {
    for target in fuzz::targets() {
        assert!(
            !target.seeds.is_empty(),
            "{}: no seed files found",
            target.name
        );
        let found = fuzz::run(&target, 10_000, 0);
        assert_eq!(found.inputs, 10_000);
        let panics: Vec<String> = found
            .panics
            .iter()
            .map(|(input, message)| format!("{} bytes: {message}", input.len()))
            .collect();
        assert!(panics.is_empty(), "{}: {panics:?}", target.name);
        assert!(
            found.slow.is_empty(),
            "{}: {} slow inputs",
            target.name,
            found.slow.len()
        );
    }
}

#[test]
fn the_mutator_is_seeded() {
    let target = &fuzz::targets()[0];
    let inputs = |seed| {
        let mut rng = fuzz::Rng::new(seed);
        (0..50)
            .map(|_| fuzz::mutate(&target.seeds, &mut rng))
            .collect::<Vec<_>>()
    };
    assert_eq!(inputs(7), inputs(7));
    assert_ne!(inputs(7), inputs(8));
}
