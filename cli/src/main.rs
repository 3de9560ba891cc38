fn main() -> std::process::ExitCode {
    granpack_cli::run()
}
