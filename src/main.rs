//! The `safegpt` command line.

mod cli;

/// mimalloc: the simulator and the learned layer allocate many small, short-lived vectors, and
/// glibc's allocator took a quarter of training time on two threads.
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

fn main() -> std::process::ExitCode {
    cli::main()
}
