//! The `quadsim` binary: the command line of [`quadsim_cli::cli`].

fn main() -> std::process::ExitCode {
    quadsim_cli::cli::default_sigpipe();
    std::process::ExitCode::from(quadsim_cli::cli::main_with(std::env::args_os()))
}
