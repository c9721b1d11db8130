//! A serial port (or pseudo-terminal) opened raw, with reads that wait at most a
//! bounded time.

use std::fs::{File, OpenOptions};
use std::io::{self, Read, Write};
use std::os::fd::AsRawFd;
use std::os::unix::fs::OpenOptionsExt;
use std::path::{Path, PathBuf};
use std::time::Duration;

/// An open port.
#[derive(Debug)]
pub struct SerialPort {
    file: File,
    path: PathBuf,
}

/// The termios speed constant for `baud`.
fn speed(baud: u32) -> io::Result<libc::speed_t> {
    Ok(match baud {
        9600 => libc::B9600,
        57_600 => libc::B57600,
        115_200 => libc::B115200,
        230_400 => libc::B230400,
        460_800 => libc::B460800,
        921_600 => libc::B921600,
        1_000_000 => libc::B1000000,
        2_000_000 => libc::B2000000,
        _ => {
            return Err(io::Error::new(
                io::ErrorKind::InvalidInput,
                format!("unsupported baud rate {baud}"),
            ))
        }
    })
}

impl SerialPort {
    /// Opens `path` raw (no echo, no line discipline, 8N1) at `baud`.
    pub fn open(path: &Path, baud: u32) -> io::Result<Self> {
        let file = OpenOptions::new()
            .read(true)
            .write(true)
            .custom_flags(libc::O_NOCTTY | libc::O_NONBLOCK)
            .open(path)?;
        let fd = file.as_raw_fd();
        // SAFETY: `fd` is an open descriptor owned by `file`; `t` is a valid termios.
        unsafe {
            let mut t: libc::termios = std::mem::zeroed();
            if libc::tcgetattr(fd, &mut t) != 0 {
                return Err(io::Error::last_os_error());
            }
            libc::cfmakeraw(&mut t);
            t.c_cflag |= libc::CLOCAL | libc::CREAD;
            let s = speed(baud)?;
            libc::cfsetispeed(&mut t, s);
            libc::cfsetospeed(&mut t, s);
            if libc::tcsetattr(fd, libc::TCSANOW, &t) != 0 {
                return Err(io::Error::last_os_error());
            }
        }
        Ok(Self {
            file,
            path: path.to_path_buf(),
        })
    }

    /// The port's path.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Writes all of `bytes`, or fails with [`io::ErrorKind::TimedOut`] when the port
    /// has not taken them within `timeout` (a port that never drains, for example
    /// with hardware flow control on and no peer). What is still queued is then
    /// discarded, so that closing the port does not wait for it to drain and no stale
    /// setpoint goes out later.
    pub fn write_all(&mut self, bytes: &[u8], timeout: Duration) -> io::Result<()> {
        let until = std::time::Instant::now() + timeout;
        let mut rest = bytes;
        while !rest.is_empty() {
            match self.file.write(rest) {
                Ok(0) => return Err(io::Error::new(io::ErrorKind::WriteZero, "port closed")),
                Ok(n) => rest = &rest[n..],
                Err(e) if e.kind() == io::ErrorKind::WouldBlock => {
                    let now = std::time::Instant::now();
                    if now >= until {
                        self.discard_output();
                        return Err(io::Error::new(
                            io::ErrorKind::TimedOut,
                            format!("{} did not drain within {timeout:?}", self.path.display()),
                        ));
                    }
                    self.wait(libc::POLLOUT, (until - now).min(Duration::from_millis(10)))?
                }
                Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
                Err(e) => return Err(e),
            }
        }
        Ok(())
    }

    /// Discards what is queued for output and not yet sent.
    fn discard_output(&self) {
        // SAFETY: an open descriptor owned by `self.file`.
        unsafe {
            libc::tcflush(self.file.as_raw_fd(), libc::TCOFLUSH);
        }
    }

    /// Reads what is available, waiting at most `timeout` for the first byte; an
    /// empty result means nothing arrived.
    pub fn read_available(&mut self, buf: &mut [u8], timeout: Duration) -> io::Result<usize> {
        match self.file.read(buf) {
            Ok(0) => Err(io::Error::new(io::ErrorKind::UnexpectedEof, "port closed")),
            Ok(n) => Ok(n),
            Err(e) if e.kind() == io::ErrorKind::WouldBlock => {
                self.wait(libc::POLLIN, timeout)?;
                match self.file.read(buf) {
                    Ok(0) => Err(io::Error::new(io::ErrorKind::UnexpectedEof, "port closed")),
                    Ok(n) => Ok(n),
                    Err(e) if e.kind() == io::ErrorKind::WouldBlock => Ok(0),
                    Err(e) => Err(e),
                }
            }
            Err(e) => Err(e),
        }
    }

    /// Waits until `events` or `timeout`; a hang-up is an error.
    fn wait(&self, events: libc::c_short, timeout: Duration) -> io::Result<()> {
        let mut p = libc::pollfd {
            fd: self.file.as_raw_fd(),
            events,
            revents: 0,
        };
        // SAFETY: one valid pollfd.
        let rc = unsafe {
            libc::poll(
                &mut p,
                1,
                timeout.as_millis().min(i32::MAX as u128) as libc::c_int,
            )
        };
        if rc < 0 {
            let e = io::Error::last_os_error();
            return if e.kind() == io::ErrorKind::Interrupted {
                Ok(())
            } else {
                Err(e)
            };
        }
        if p.revents & (libc::POLLHUP | libc::POLLERR) != 0 && p.revents & libc::POLLIN == 0 {
            return Err(io::Error::new(io::ErrorKind::BrokenPipe, "port hung up"));
        }
        Ok(())
    }
}
