fn main() {
    if let Err(e) = granudem::cli::main() {
        eprintln!("error: {e}");
        std::process::exit(e.exit_code());
    }
}
