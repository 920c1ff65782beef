fn main() -> std::process::ExitCode {
    drum::cli::main()
}
