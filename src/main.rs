use clap::Parser;

fn main() {
    let cli = refspread::cli::Cli::parse();
    if let Err(e) = refspread::cli::main_with(cli) {
        eprintln!("error: {e:#}");
        std::process::exit(2);
    }
}
