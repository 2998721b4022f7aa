//! Writes the `rig estimate` benchmark input (600 s, 60 000 rows) to the path given:
//! `cargo run --release -p rig --example estimate_trace -- /tmp/trace.csv`.

#[path = "../benches/estimate_trace/mod.rs"]
mod estimate_trace;

fn main() -> std::process::ExitCode {
    let Some(path) = std::env::args_os().nth(1) else {
        eprintln!("usage: estimate_trace OUT.csv");
        return std::process::ExitCode::from(2);
    };
    if let Err(e) = std::fs::write(&path, estimate_trace::trace_600s()) {
        eprintln!("{}: {e}", std::path::Path::new(&path).display());
        return std::process::ExitCode::from(5);
    }
    std::process::ExitCode::SUCCESS
}
