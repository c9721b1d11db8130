//! A child process that never outlives its test.

use std::process::{Child, Command};
use std::time::{Duration, Instant};

/// How long a child has between SIGTERM and SIGKILL when its guard drops.
pub const STOP_GRACE: Duration = Duration::from_secs(5);

/// Owns a child process: on drop, pass or fail, the child gets SIGTERM (so that a
/// process that stops its motors on the way out does), then SIGKILL after
/// [`STOP_GRACE`], and is reaped.
#[derive(Debug)]
pub struct ChildGuard(pub Child);

impl ChildGuard {
    /// The child's pid.
    pub fn id(&self) -> u32 {
        self.0.id()
    }

    /// The child itself.
    pub fn child(&mut self) -> &mut Child {
        &mut self.0
    }
}

impl From<Child> for ChildGuard {
    fn from(child: Child) -> Self {
        Self(child)
    }
}

impl Drop for ChildGuard {
    fn drop(&mut self) {
        if self.0.try_wait().ok().flatten().is_none() {
            let _ = Command::new("kill")
                .args(["-TERM", &self.0.id().to_string()])
                .status();
            let until = Instant::now() + STOP_GRACE;
            while self.0.try_wait().ok().flatten().is_none() && Instant::now() < until {
                std::thread::sleep(Duration::from_millis(20));
            }
            let _ = self.0.kill();
        }
        let _ = self.0.wait();
    }
}
