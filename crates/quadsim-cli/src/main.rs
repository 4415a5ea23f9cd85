//! The `quadsim` binary: the command line of [`quadsim_cli::cli`].

fn main() -> std::process::ExitCode {
    std::process::ExitCode::from(quadsim_cli::cli::main_with(std::env::args_os()))
}
