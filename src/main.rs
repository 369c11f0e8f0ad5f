//! The `grains` binary: parse, dispatch, print errors with their causes. Exit codes: 0
//! success, 1 a failure while working, 2 bad input (a value, a file, a terminal that
//! cannot be used), 3 work done but some of it stopped at a cap (a study's capped
//! cases), as the error's kind says.

use clap::Parser;
use grains::cli::{Cli, run};

fn main() {
    // A closed output pipe (`grains replay DIR --summary | head`) ends the process
    // quietly, as for any Unix tool, instead of a panic from `println!`.
    #[cfg(unix)]
    // SAFETY: called first thing in `main`, before any thread is started; SIG_DFL is a
    // valid disposition for SIGPIPE.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            use clap::error::ErrorKind;
            if matches!(e.kind(), ErrorKind::DisplayHelp | ErrorKind::DisplayVersion) {
                let _ = e.print();
                std::process::exit(0);
            }
            // clap's message names the argument, the value and what is allowed; keep it
            // and drop the trailing hint so the error stays one clear statement.
            let text = e.render().to_string();
            let text = text
                .split("\nFor more information")
                .next()
                .unwrap_or(&text)
                .trim_end()
                .replace("\n\nUsage: ", " — usage: ")
                .replace("\n  ", " ")
                .replace('\n', " ");
            eprintln!("{text}");
            std::process::exit(2);
        }
    };
    if let Err(e) = run(cli) {
        eprintln!("error: {}", with_causes(&e));
        std::process::exit(e.exit_code());
    }
}

/// The error's message followed by its causes, on one line. Some layers already write
/// their cause into their own message (an io error, a parser's message): a cause whose
/// text is already there is not repeated.
fn with_causes(e: &dyn std::error::Error) -> String {
    let mut text = e.to_string();
    let mut cause = e.source();
    while let Some(c) = cause {
        let more = c.to_string();
        if !text.contains(&more) {
            text.push_str(": ");
            text.push_str(&more);
        }
        cause = c.source();
    }
    text
}
