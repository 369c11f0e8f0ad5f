//! The explorer in a real pseudo-terminal, as a user's terminal emulator runs it: what
//! it does when that terminal goes away. (The key map and views are tested on the
//! TestBackend in `app`; this is about the process and its terminal.)

#![cfg(unix)]

use std::ffi::CStr;
use std::fs::File;
use std::io::Read;
use std::os::fd::{AsRawFd, FromRawFd};
use std::os::unix::process::CommandExt;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// A new pseudo-terminal of 100 × 36 cells: its master side and its slave's path.
fn open_pty() -> (File, String) {
    // SAFETY: plain libc calls on a descriptor we own; ptsname's buffer is copied at
    // once, before any other pty call.
    unsafe {
        let fd = libc::posix_openpt(libc::O_RDWR | libc::O_NOCTTY);
        assert!(
            fd >= 0,
            "no pseudo-terminal: {}",
            std::io::Error::last_os_error()
        );
        // Not inherited by the explorer, or its terminal would never hang up.
        assert_eq!(libc::fcntl(fd, libc::F_SETFD, libc::FD_CLOEXEC), 0);
        assert_eq!(libc::grantpt(fd), 0);
        assert_eq!(libc::unlockpt(fd), 0);
        let name = CStr::from_ptr(libc::ptsname(fd))
            .to_string_lossy()
            .into_owned();
        let size = libc::winsize {
            ws_row: 36,
            ws_col: 100,
            ws_xpixel: 0,
            ws_ypixel: 0,
        };
        assert_eq!(libc::ioctl(fd, libc::TIOCSWINSZ, &size), 0);
        (File::from_raw_fd(fd), name)
    }
}

/// Reads what the terminal shows for up to `wait`, returning how many bytes came.
fn drain(master: &mut File, wait: Duration) -> usize {
    let end = Instant::now() + wait;
    let mut got = 0;
    let mut buf = [0u8; 8192];
    while Instant::now() < end {
        let mut fd = libc::pollfd {
            fd: master.as_raw_fd(),
            events: libc::POLLIN,
            revents: 0,
        };
        // SAFETY: one valid pollfd.
        if unsafe { libc::poll(&mut fd, 1, 50) } > 0 {
            match master.read(&mut buf) {
                Ok(0) | Err(_) => break,
                Ok(n) => got += n,
            }
        }
    }
    got
}

#[test]
fn the_explorer_quits_when_its_terminal_hangs_up() {
    // A terminal emulator killed (or a tmux server) closes the pty's master side: the
    // explorer gets SIGHUP and its terminal reads end of file. It used to spin a core
    // in crossterm's input loop for ever, deaf to SIGTERM. Paused, so that it draws
    // nothing after its first frames and only its input side can notice.
    let (mut master, slave) = open_pty();
    let tty = File::options().read(true).write(true).open(&slave).unwrap();
    let dir = tempfile_dir();
    let mut explorer = Command::new(env!("CARGO_BIN_EXE_grains"));
    explorer
        .args(["explore", "-n", "30", "--paused", "--sessions"])
        .arg(&dir)
        .stdin(Stdio::from(tty.try_clone().unwrap()))
        .stdout(Stdio::from(tty.try_clone().unwrap()))
        .stderr(Stdio::from(tty));
    // SAFETY: setsid and ioctl are async-signal-safe; the child makes the pty its
    // controlling terminal, as a shell in a terminal emulator does.
    unsafe {
        explorer.pre_exec(|| {
            libc::setsid();
            libc::ioctl(0, libc::TIOCSCTTY, 0);
            Ok(())
        });
    }
    let mut child = explorer.spawn().unwrap();
    // The command holds the slave side open until dropped.
    drop(explorer);
    let shown = drain(&mut master, Duration::from_secs(4));
    assert!(shown > 500, "the explorer drew {shown} bytes");
    assert!(
        child.try_wait().unwrap().is_none(),
        "the explorer ended early"
    );

    drop(master);
    let end = Instant::now() + Duration::from_secs(15);
    let status = loop {
        if let Some(status) = child.try_wait().unwrap() {
            break status;
        }
        if Instant::now() > end {
            child.kill().unwrap();
            child.wait().unwrap();
            panic!("the explorer still ran 15 s after its terminal hung up");
        }
        std::thread::sleep(Duration::from_millis(50));
    };
    assert!(status.success(), "it quit as `q` does, got {status}");
    // Quitting as `q` does syncs the recording: the session replays.
    let sessions: Vec<_> = std::fs::read_dir(&dir).unwrap().collect();
    assert_eq!(sessions.len(), 1, "one session recorded");
    let session = sessions[0].as_ref().unwrap().path();
    let verify = super::common::grains(&[
        std::ffi::OsStr::new("replay"),
        session.as_os_str(),
        std::ffi::OsStr::new("--summary"),
    ]);
    assert!(verify.status.success(), "{verify:?}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A fresh folder under the system's temporary one.
fn tempfile_dir() -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("grains-hangup-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}
