//! Profile helper for the solver's own cost: `cargo run --release --example solver_replay --
//! studies/optimise.toml [replays]` runs `kedopt::run::overhead::solver_overhead` (the study's
//! run, then its replays from the recorded history) and prints what it measured. Run it under
//! `perf record` to see where the solver's time goes.

// (the allocator the kedopt binary uses, so that the profile is the CLI's)
#[global_allocator]
static GLOBAL: mimalloc::MiMalloc = mimalloc::MiMalloc;

fn main() {
    let mut args = std::env::args().skip(1);
    let path = args
        .next()
        .unwrap_or_else(|| "studies/optimise.toml".into());
    let replays: usize = args.next().and_then(|s| s.parse().ok()).unwrap_or(5);
    let study = kedopt::study::Study::load(std::path::Path::new(&path)).expect("study");
    let exec = kedopt::exec::Executor::tuned();
    let o = exec
        .install(|| kedopt::run::overhead::solver_overhead(&study, &exec, replays))
        .expect("run");
    println!("{}", serde_json::to_string_pretty(&o).unwrap());
}
