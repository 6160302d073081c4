//! The `aeirl` command. All the work is in the library; errors reach the user as one line.

fn main() {
    if let Err(error) = aeirl::cli::main() {
        eprintln!("error: {error:#}");
        std::process::exit(2);
    }
}
