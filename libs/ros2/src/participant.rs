//! A DDS participant and one ROS 2 node on it, on the domain and the network
//! interfaces of the deployment file.

use crate::messages::RosMessage;
use anyhow::{anyhow, Context as _, Result};
use ros2_client::{Context, MessageTypeName, Name, Node, NodeName, NodeOptions, QosProfile};
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};
use std::net::IpAddr;

/// Where the participant joins the ROS 2 graph: `domain_id` and `interfaces` of a
/// process's `ros2` table.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ParticipantConfig {
    /// The DDS domain (`ROS_DOMAIN_ID`, 0-232). Unset: `ROS_DOMAIN_ID` from the
    /// environment, else 0.
    pub domain_id: Option<u16>,
    /// The addresses of the interfaces to use (`["192.168.1.10"]`); empty: every
    /// interface, as ROS 2 does.
    pub interfaces: Vec<IpAddr>,
}

/// The largest domain id whose ports fit (the RTPS port formula with the default
/// port base and gain).
pub const MAX_DOMAIN_ID: u16 = 232;

impl ParticipantConfig {
    /// The domain: the key, else `ROS_DOMAIN_ID`, else 0.
    pub fn domain(&self) -> Result<u16> {
        let domain = match self.domain_id {
            Some(d) => d,
            None => match std::env::var("ROS_DOMAIN_ID") {
                Ok(v) if !v.trim().is_empty() => v
                    .trim()
                    .parse()
                    .with_context(|| format!("ROS_DOMAIN_ID={v:?} is not a number"))?,
                _ => 0,
            },
        };
        if domain > MAX_DOMAIN_ID {
            return Err(anyhow!("ROS 2 domain {domain} is above {MAX_DOMAIN_ID}"));
        }
        Ok(domain)
    }
}

/// One ROS 2 node on its own participant.
pub struct Ros2Node {
    node: Node,
    /// The node's name, for messages.
    pub name: String,
}

/// Splits `/camera/image_raw` into the namespace `/camera` and the name `image_raw`.
fn topic_name(topic: &str) -> Result<Name> {
    let t = topic.trim();
    let absolute = if t.starts_with('/') {
        t.to_owned()
    } else {
        format!("/{t}")
    };
    let (ns, base) = absolute.rsplit_once('/').expect("has a slash");
    let ns = if ns.is_empty() { "/" } else { ns };
    Name::new(ns, base).map_err(|e| anyhow!("topic {topic:?} is not a ROS 2 name: {e:?}"))
}

/// Why `topic` is not a ROS 2 topic name (`/camera/image_raw`), if it is not: for the
/// configuration's checks, which name the key.
pub fn topic_problem(topic: &str) -> Option<String> {
    if topic.trim().is_empty() || topic.contains(char::is_whitespace) {
        return Some(format!("{topic:?} is not a topic"));
    }
    topic_name(topic).err().map(|e| e.to_string())
}

/// Why `domain_id` cannot be a DDS domain, if it cannot.
pub fn domain_problem(domain_id: Option<u16>) -> Option<String> {
    domain_id
        .filter(|d| *d > MAX_DOMAIN_ID)
        .map(|d| format!("{d} is above {MAX_DOMAIN_ID}, the largest domain whose ports fit"))
}

/// Runs `f` with every blockable signal blocked in this thread, then restores the
/// mask: threads that `f` starts never take a signal.
fn with_signals_blocked<T>(f: impl FnOnce() -> T) -> T {
    // SAFETY: `sigset_t`s are plain data, initialised by `sigfillset` and filled in
    // by `pthread_sigmask`; the calls only change this thread's mask.
    unsafe {
        let mut all: libc::sigset_t = std::mem::zeroed();
        let mut old: libc::sigset_t = std::mem::zeroed();
        libc::sigfillset(&mut all);
        libc::pthread_sigmask(libc::SIG_BLOCK, &all, &mut old);
        let out = f();
        libc::pthread_sigmask(libc::SIG_SETMASK, &old, std::ptr::null_mut());
        out
    }
}

impl Ros2Node {
    /// Joins the graph as node `/<namespace>/<name>`.
    pub fn open(cfg: &ParticipantConfig, namespace: &str, name: &str) -> Result<Self> {
        let domain = cfg.domain()?;
        let mut builder = rustdds::DomainParticipantBuilder::new(domain);
        if !cfg.interfaces.is_empty() {
            builder = builder.with_only_networks(cfg.interfaces.iter().copied());
        }
        // RustDDS's event loop ends on the first `EINTR` ("dp_event_loop poll
        // failed: Interrupted system call"): a SIGTERM delivered to its thread would
        // stop it before the process's last zero command is sent. Its threads start
        // here and inherit this thread's signal mask, so every signal is blocked
        // while they start and delivered to the process's own threads only.
        let participant = with_signals_blocked(|| builder.build())
            .map_err(|e| anyhow!("create a DDS participant on domain {domain}: {e:?}"))?;
        let context = Context::from_domain_participant(participant)
            .map_err(|e| anyhow!("create the ROS 2 context: {e:?}"))?;
        let node_name = NodeName::new(namespace, name)
            .map_err(|e| anyhow!("node name {namespace:?}/{name:?}: {e:?}"))?;
        let node = context
            .new_node(node_name, NodeOptions::new().enable_rosout(false))
            .map_err(|e| anyhow!("create ROS 2 node {name:?}: {e:?}"))?;
        tracing::info!(domain, interfaces = ?cfg.interfaces, node = name, "joined the ROS 2 graph");
        Ok(Self {
            node,
            name: name.to_owned(),
        })
    }

    /// The topic `topic` of type `M`.
    fn topic<M: RosMessage>(&mut self, topic: &str, qos: &QosProfile) -> Result<rustdds::Topic> {
        let name = topic_name(topic)?;
        self.node
            .create_topic(&name, MessageTypeName::new(M::PACKAGE, M::NAME), qos)
            .map_err(|e| anyhow!("topic {topic}: {e:?}"))
    }

    /// A publisher of `M` on `topic`.
    pub fn publisher<M: RosMessage + Serialize>(
        &mut self,
        topic: &str,
        qos: QosProfile,
    ) -> Result<ros2_client::Publisher<M>> {
        let t = self.topic::<M>(topic, &qos)?;
        self.node
            .create_publisher(&t, None)
            .map_err(|e| anyhow!("publish on {topic}: {e:?}"))
    }

    /// A subscription to `M` on `topic`.
    pub fn subscription<M: RosMessage + DeserializeOwned + 'static>(
        &mut self,
        topic: &str,
        qos: QosProfile,
    ) -> Result<ros2_client::Subscription<M>> {
        let t = self.topic::<M>(topic, &qos)?;
        self.node
            .create_subscription(&t, None)
            .map_err(|e| anyhow!("subscribe to {topic}: {e:?}"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_topic_splits_into_namespace_and_name() {
        let n = topic_name("/camera/image_raw").unwrap();
        assert_eq!(n.to_string(), "/camera/image_raw");
        assert_eq!(topic_name("cmd_vel").unwrap().to_string(), "/cmd_vel");
        assert!(topic_name("/bad topic").is_err());
        assert!(topic_problem("/cmd_vel").is_none());
        assert!(topic_problem("/bad topic").is_some() && topic_problem("").is_some());
        assert!(
            topic_problem("/9lives").is_some(),
            "a ROS 2 name starts with a letter"
        );
    }

    #[test]
    fn a_domain_above_the_port_range_is_refused() {
        let cfg = ParticipantConfig {
            domain_id: Some(233),
            ..Default::default()
        };
        assert!(cfg.domain().unwrap_err().to_string().contains("232"));
        assert!(domain_problem(Some(233)).unwrap().contains("232"));
        assert!(domain_problem(Some(232)).is_none() && domain_problem(None).is_none());
    }
}
