//! `svrf`: single view → radiance field. The command line is the library's
//! (`svrf_cli`), so tests can parse what the docs say to type.

fn main() -> std::process::ExitCode {
    svrf_cli::main()
}
