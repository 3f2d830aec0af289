//! `cargo run --release -p fuzz -- [--inputs N] [--seed S] [TARGET...]`: runs each target (all
//! by default) for N mutated inputs and prints a table; writes any crashing input to
//! `fuzz-crash-TARGET-K.bin` and exits 1 when one panicked or hung.

use std::process::ExitCode;

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let (mut inputs, mut seed, mut names) = (10_000u64, 0u64, Vec::new());
    let mut i = 0;
    while i < args.len() {
        match args[i].as_str() {
            flag @ ("--inputs" | "--seed") => {
                let Some(n) = args.get(i + 1).and_then(|v| v.parse::<u64>().ok()) else {
                    eprintln!("error: {flag} needs a whole number");
                    return ExitCode::from(2);
                };
                if flag == "--inputs" {
                    inputs = n;
                } else {
                    seed = n;
                }
                i += 2;
            }
            name => {
                names.push(name.to_string());
                i += 1;
            }
        }
    }
    let known: Vec<&str> = fuzz::targets().iter().map(|t| t.name).collect();
    if let Some(unknown) = names.iter().find(|n| !known.contains(&n.as_str())) {
        eprintln!(
            "error: no target `{unknown}` (targets: {})",
            known.join(", ")
        );
        return ExitCode::from(2);
    }
    let mut failed = false;
    println!(
        "{:<8} {:>10} {:>7} {:>6} {:>12} {:>9}",
        "target", "inputs", "panics", "hangs", "slowest ms", "seconds"
    );
    for target in fuzz::targets() {
        if !names.is_empty() && !names.iter().any(|n| n == target.name) {
            continue;
        }
        let started = std::time::Instant::now();
        let found = fuzz::run(&target, inputs, seed);
        println!(
            "{:<8} {:>10} {:>7} {:>6} {:>12.3} {:>9.1}",
            target.name,
            found.inputs,
            found.panics.len(),
            found.slow.len(),
            found.slowest.as_secs_f64() * 1000.0,
            started.elapsed().as_secs_f64()
        );
        for (k, (input, message)) in found.panics.iter().enumerate() {
            let file = format!("fuzz-crash-{}-{k}.bin", target.name);
            let _ = std::fs::write(&file, input);
            eprintln!("  panic ({message}): input written to {file}");
        }
        failed |= !found.panics.is_empty() || !found.slow.is_empty();
    }
    if failed {
        ExitCode::from(1)
    } else {
        ExitCode::SUCCESS
    }
}
