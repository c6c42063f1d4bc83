//! The `scmflow` binary: parses arguments and wires; the library does the work. `main` is the
//! single place where an error becomes an exit code.

mod cli;

/// Large buffers on huge pages where the kernel gives them (`scmflow::hugepages`).
#[global_allocator]
static ALLOCATOR: scmflow::hugepages::HugePages = scmflow::hugepages::HugePages;

fn main() -> std::process::ExitCode {
    match cli::main() {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e:#}");
            cli::exit_code_of(&e)
        }
    }
}
