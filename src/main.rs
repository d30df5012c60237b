//! `ik-playground`: parse arguments, run a subcommand (or open the window).

use std::process::ExitCode;

use clap::Parser;
use ik_playground::cli::{self, Cli};

fn main() -> ExitCode {
    let launched = std::time::Instant::now();
    env_logger::Builder::from_env(
        env_logger::Env::default().default_filter_or("warn,wgpu_hal=error"),
    )
    .init();
    // interrupted (Ctrl-C, SIGTERM) while writing: leave no temporary file behind
    let _ =
        ctrlc::set_handler(|| ik_playground::io::files::remove_pending_temporaries_and_exit(130));
    let args = match Cli::try_parse() {
        Ok(a) => a,
        Err(e) => {
            let code = e.exit_code();
            let _ = e.print();
            return ExitCode::from(code.clamp(0, 255) as u8);
        }
    };
    let allowed = args.allowed_folders();
    let result = match args.command {
        Some(command) => cli::run(command, &allowed),
        None => cli::check_window_rig(args.rig.as_deref()).and_then(|()| {
            cli::open_window(
                args.rig.as_deref(),
                args.dump_state.as_deref(),
                &allowed,
                launched,
            )
        }),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        // `ik-playground info x | head`: the reader went away; that is not an error.
        Err(e) if is_broken_pipe(&e) => ExitCode::SUCCESS,
        Err(e) if e.downcast_ref::<cli::UsageError>().is_some() => {
            eprintln!("error: {}", format!("{e:#}").replace('\n', " "));
            ExitCode::from(2)
        }
        Err(e) => {
            let msg = format!("{e:#}").replace('\n', " ");
            eprintln!("error: {msg}");
            ExitCode::from(1)
        }
    }
}

fn is_broken_pipe(e: &anyhow::Error) -> bool {
    e.chain()
        .filter_map(|c| c.downcast_ref::<std::io::Error>())
        .any(|io| io.kind() == std::io::ErrorKind::BrokenPipe)
}
