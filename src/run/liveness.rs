//! The processes' heartbeats, as the supervisor sees them: who beat last when, and
//! the tick accounting they carry (`control_ticks`, `drive_missed_ticks`, ... of the
//! summary), summed over every generation of a restarted process.

use anyhow::{anyhow, Result};
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use std::collections::BTreeMap;
use vs_ipc_types::services::open_heartbeats;
use vs_ipc_types::{Heartbeat, ProcessRole, TickCounts};

/// A heartbeat as received: which process, its pid.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Beat {
    /// The supervisor's name of the process (`camera`, ...).
    pub name: &'static str,
    /// Its pid.
    pub pid: u32,
}

/// The heartbeat subscription and the tick totals.
pub struct Heartbeats {
    subscriber: Subscriber<ipc::Service, Heartbeat, ()>,
    /// Per process, the newest counts of each pid that has beaten.
    ticks: BTreeMap<&'static str, BTreeMap<u32, TickCounts>>,
}

impl Heartbeats {
    /// Subscribes on `node`.
    pub fn new(node: &Node<ipc::Service>) -> Result<Self> {
        Ok(Self {
            subscriber: open_heartbeats(node)?
                .subscriber_builder()
                .create()
                .map_err(|e| anyhow!("subscribe to heartbeats: {e:?}"))?,
            ticks: BTreeMap::new(),
        })
    }

    /// Drains the heartbeats received since the last call. A beat whose role code
    /// names no process is dropped (and logged).
    pub fn poll(&mut self) -> Result<Vec<Beat>> {
        let mut beats = Vec::new();
        while let Some(b) = self
            .subscriber
            .receive()
            .map_err(|e| anyhow!("receive heartbeat: {e:?}"))?
        {
            let Some(role) = b.role.get() else {
                tracing::warn!(
                    code = b.role.raw(),
                    pid = b.pid,
                    "a heartbeat from no known process"
                );
                continue;
            };
            let name = role.name();
            self.ticks.entry(name).or_default().insert(b.pid, b.ticks);
            beats.push(Beat { name, pid: b.pid });
        }
        Ok(beats)
    }

    /// Ticks and missed ticks of `role`, over every process that beat as it.
    pub fn ticks(&self, role: ProcessRole) -> TickCounts {
        self.ticks
            .get(role.name())
            .into_iter()
            .flat_map(BTreeMap::values)
            .fold(TickCounts::default(), |a, c| TickCounts {
                ticks: a.ticks + c.ticks,
                missed: a.missed + c.missed,
            })
    }
}
