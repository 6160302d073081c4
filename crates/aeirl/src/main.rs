//! The `aeirl` command. All the work is in the library; errors reach the user as one line.

fn main() {
    if let Err(error) = aeirl::cli::main() {
        // A run stopped by a signal saved its state: say where, and exit as the signal asked.
        if let Some(stopped) = error.downcast_ref::<aeirl_train::stop::Stopped>() {
            eprintln!("{stopped}");
            std::process::exit(128 + stopped.signal);
        }
        eprintln!("error: {error:#}");
        std::process::exit(2);
    }
}
