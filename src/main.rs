fn main() -> std::process::ExitCode {
    granpack::cli::run()
}
