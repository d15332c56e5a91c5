use clap::Parser;

fn main() {
    let cli = mlp2rtl::cli::Cli::parse();
    if let Err(e) = mlp2rtl::cli::run(cli) {
        eprintln!("error: {e}");
        std::process::exit(e.exit_code());
    }
}
