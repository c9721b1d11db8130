//! A Foxglove WebSocket viewer, as small as the protocol allows: it connects with the
//! subprotocol `foxglove.sdk.v1`, reads the advertised channels, subscribes, and reads
//! message data (opcode 1: subscription id, log time, payload). Used by the live-view
//! tests and the live-view overhead bench. Every wait is bounded.

use std::collections::BTreeMap;
use std::net::TcpStream;
use std::time::{Duration, Instant};
use tungstenite::client::IntoClientRequest;
use tungstenite::{Message, WebSocket};

/// An advertised channel.
#[derive(Debug, Clone)]
pub struct Channel {
    /// The server's channel id.
    pub id: u64,
    /// Its topic (`/control/velocity`, ...).
    pub topic: String,
    /// The message encoding (`json`, `protobuf`).
    pub encoding: String,
    /// The schema's name.
    pub schema_name: String,
    /// The schema's encoding.
    pub schema_encoding: String,
    /// The schema itself.
    pub schema: String,
}

/// A connected viewer.
pub struct Viewer {
    /// The WebSocket, subprotocol `foxglove.sdk.v1`.
    pub socket: WebSocket<TcpStream>,
    /// By channel id.
    pub channels: BTreeMap<u64, Channel>,
    /// Subscription id -> channel id.
    subscriptions: BTreeMap<u32, u64>,
    /// The server closed the connection (the run ended).
    pub closed: bool,
}

impl Viewer {
    /// Connects to `addr`, retrying for up to `timeout` while the server starts, then
    /// waits until `min_channels` are advertised. `recv_buffer` shrinks the socket's
    /// receive buffer (a viewer on a slow link).
    pub fn connect(
        addr: &str,
        timeout: Duration,
        min_channels: usize,
        recv_buffer: Option<i32>,
    ) -> Self {
        let until = Instant::now() + timeout;
        let stream = loop {
            match TcpStream::connect(addr) {
                Ok(s) => break s,
                Err(e) => {
                    assert!(Instant::now() < until, "watchdog: connect to {addr}: {e}");
                    std::thread::sleep(Duration::from_millis(100));
                }
            }
        };
        if let Some(bytes) = recv_buffer {
            use std::os::fd::AsRawFd;
            // SAFETY: setsockopt on a socket we own, with a valid int option.
            let rc = unsafe {
                libc::setsockopt(
                    stream.as_raw_fd(),
                    libc::SOL_SOCKET,
                    libc::SO_RCVBUF,
                    (&bytes as *const i32).cast(),
                    std::mem::size_of::<i32>() as libc::socklen_t,
                )
            };
            assert_eq!(rc, 0, "SO_RCVBUF");
        }
        stream
            .set_read_timeout(Some(Duration::from_millis(500)))
            .unwrap();
        let mut request = format!("ws://{addr}/").into_client_request().unwrap();
        request
            .headers_mut()
            .insert("Sec-WebSocket-Protocol", "foxglove.sdk.v1".parse().unwrap());
        let (socket, response) = tungstenite::client(request, stream).expect("WebSocket handshake");
        assert_eq!(
            response
                .headers()
                .get("Sec-WebSocket-Protocol")
                .map(|v| v.to_str().unwrap()),
            Some("foxglove.sdk.v1")
        );
        let mut viewer = Self {
            socket,
            channels: BTreeMap::new(),
            subscriptions: BTreeMap::new(),
            closed: false,
        };
        while viewer.channels.len() < min_channels {
            assert!(
                Instant::now() < until,
                "watchdog: {min_channels} channels advertised, have {:?}",
                viewer.channels
            );
            viewer.read_one();
        }
        viewer
    }

    /// Reads one message (or times out); a message data frame is returned as
    /// `(topic, payload)`, advertisements are noted. A closed connection sets
    /// `closed`; any other error panics.
    pub fn read_one(&mut self) -> Option<(String, Vec<u8>)> {
        if self.closed {
            return None;
        }
        match self.socket.read() {
            Ok(Message::Text(text)) => {
                let v: serde_json::Value = serde_json::from_str(&text).unwrap();
                if v["op"] == "advertise" {
                    for c in v["channels"].as_array().unwrap() {
                        let s = |k: &str| c[k].as_str().unwrap_or_default().to_string();
                        let ch = Channel {
                            id: c["id"].as_u64().unwrap(),
                            topic: s("topic"),
                            encoding: s("encoding"),
                            schema_name: s("schemaName"),
                            schema_encoding: s("schemaEncoding"),
                            schema: s("schema"),
                        };
                        self.channels.insert(ch.id, ch);
                    }
                }
                None
            }
            Ok(Message::Binary(b)) if b.first() == Some(&1) && b.len() >= 13 => {
                let sub = u32::from_le_bytes(b[1..5].try_into().unwrap());
                let channel = self.subscriptions.get(&sub)?;
                Some((self.channels[channel].topic.clone(), b[13..].to_vec()))
            }
            Ok(_) => None,
            Err(tungstenite::Error::Io(e))
                if matches!(
                    e.kind(),
                    std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                ) =>
            {
                None
            }
            Err(
                tungstenite::Error::ConnectionClosed
                | tungstenite::Error::AlreadyClosed
                | tungstenite::Error::Protocol(
                    tungstenite::error::ProtocolError::ResetWithoutClosingHandshake,
                ),
            ) => {
                self.closed = true;
                None
            }
            Err(e) => panic!("live view connection: {e}"),
        }
    }

    /// Subscribes to every advertised channel.
    pub fn subscribe_all(&mut self) {
        let subs: Vec<serde_json::Value> = self
            .channels
            .keys()
            .enumerate()
            .map(|(i, id)| {
                self.subscriptions.insert(i as u32 + 1, *id);
                serde_json::json!({"id": i + 1, "channelId": id})
            })
            .collect();
        let msg = serde_json::json!({"op": "subscribe", "subscriptions": subs});
        self.socket
            .send(Message::Text(msg.to_string().into()))
            .unwrap();
    }
}
