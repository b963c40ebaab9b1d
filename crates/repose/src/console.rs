//! Standard output and standard error without panics.
//!
//! `println!` and `eprintln!` panic when the write fails: a reader that closed the pipe
//! (`repose check CASE | head -1`) or a full disk (`> /dev/full`) would end a finished command
//! with a panic and exit code 101. The command line writes its report through [`Stdout`]
//! instead, and every line of this crate for standard error goes through the crate's own
//! `eprintln!` ([`error_line`]), which drops what cannot be written.

use std::io::{self, ErrorKind, Write};

/// The command's report on standard output. A closed reader (a broken pipe) ends the report
/// quietly: the rest of it is dropped and the command goes on to its end and its exit code, as
/// nobody reads it. Any other write error (a full disk) is returned, for the command to say and
/// exit 1.
#[derive(Debug, Default)]
pub struct Stdout {
    closed: bool,
}

impl Stdout {
    /// Standard output, not yet found closed.
    pub fn new() -> Self {
        Self::default()
    }

    /// Whether the reader closed standard output (what was written after that was dropped).
    pub fn closed(&self) -> bool {
        self.closed
    }

    fn quiet<T>(&mut self, result: io::Result<T>, dropped: T) -> io::Result<T> {
        match result {
            Err(e) if e.kind() == ErrorKind::BrokenPipe => {
                self.closed = true;
                Ok(dropped)
            }
            r => r,
        }
    }
}

impl Write for Stdout {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        if self.closed {
            return Ok(buf.len());
        }
        let written = io::stdout().lock().write(buf);
        self.quiet(written, buf.len())
    }

    fn flush(&mut self) -> io::Result<()> {
        if self.closed {
            return Ok(());
        }
        let flushed = io::stdout().lock().flush();
        self.quiet(flushed, ())
    }
}

/// Writes one line to standard error; a line that cannot be written (standard error closed or
/// full) is dropped, as there is nowhere left to say so. What the crate's `eprintln!` calls.
pub fn error_line(args: std::fmt::Arguments<'_>) {
    let mut err = io::stderr().lock();
    let _ = err.write_fmt(args).and_then(|()| err.write_all(b"\n"));
}

/// `eprintln!` that does not panic when standard error cannot be written ([`error_line`]); it
/// stands in for the standard macro throughout this crate.
#[macro_export]
macro_rules! eprintln {
    () => {
        $crate::console::error_line(format_args!(""))
    };
    ($($arg:tt)*) => {
        $crate::console::error_line(format_args!($($arg)*))
    };
}
