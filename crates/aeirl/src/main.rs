//! The `aeirl` command: the command line with the built-in plugins. All the work is in the library.

fn main() -> std::process::ExitCode {
    aeirl::main_with(&aeirl::builtin_plugins())
}
