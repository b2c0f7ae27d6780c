//! `dthsim run --live`: a Foxglove WebSocket server (the `foxglove` crate's, protocol
//! `foxglove.sdk.v1`) that mirrors every message the MCAP sink writes, with the same topics,
//! schemas, bytes and log times (simulation time in nanoseconds), so Foxglove's "Open
//! connection" shows the run while it is computed. The server has its own context: nothing else
//! is logged to it. A slow client gets the newest messages (the server's per-client queue drops
//! the oldest); the file is always complete.

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use foxglove::websocket::{ChannelView, Client, ServerListener};
use foxglove::{
    ChannelBuilder, Context, PartialMetadata, RawChannel, Schema, WebSocketServer,
    WebSocketServerHandle,
};

use super::json::TOPICS;
use super::{OutputError, TopicEncoding};

/// Counts subscriptions, so a run can wait for its viewer.
#[derive(Default)]
struct Subscriptions(AtomicUsize);

impl ServerListener for Subscriptions {
    fn on_subscribe(&self, _client: Client, _channel: ChannelView<'_>) {
        self.0.fetch_add(1, Ordering::SeqCst);
    }
}

/// The running server and one raw channel per topic.
pub struct LiveServer {
    handle: Option<WebSocketServerHandle>,
    channels: Vec<Arc<RawChannel>>,
    subscriptions: Arc<Subscriptions>,
    // keeps the channels' context alive for the server's lifetime
    _context: Arc<Context>,
}

impl LiveServer {
    /// Binds `host:port` (port 0: any free port) and advertises every topic of the MCAP file
    /// with its schema.
    pub fn start(host: &str, port: u16) -> Result<Self, OutputError> {
        let schemas = super::mcap_sink::topic_schemas(&format!("live {host}:{port}"))?;
        let address = format!("{host}:{port}");
        let err = |reason: String| OutputError::Live {
            address: address.clone(),
            reason,
        };
        let context = Context::new();
        let mut channels = Vec::with_capacity(TOPICS.len());
        for (spec, (name, encoding, data)) in TOPICS.iter().zip(&schemas) {
            let message_encoding = match spec.encoding {
                TopicEncoding::Json => "json",
                TopicEncoding::Protobuf => "protobuf",
            };
            let channel = ChannelBuilder::new(spec.topic)
                .message_encoding(message_encoding)
                .schema(Schema::new(name.clone(), encoding.clone(), data.clone()))
                .context(&context)
                .build_raw()
                .map_err(|e| err(format!("cannot create channel {}: {e}", spec.topic)))?;
            channels.push(channel);
        }
        let subscriptions = Arc::new(Subscriptions::default());
        let handle = WebSocketServer::new()
            .name("dthsim")
            .message_backlog_size(MESSAGE_BACKLOG)
            .bind(host, port)
            .context(&context)
            .listener(subscriptions.clone())
            .start_blocking()
            .map_err(|e| err(e.to_string()))?;
        Ok(Self {
            handle: Some(handle),
            channels,
            subscriptions,
            _context: context,
        })
    }

    /// The bound port.
    pub fn port(&self) -> u16 {
        self.handle.as_ref().map_or(0, |h| h.port())
    }

    /// Blocks until a client has subscribed to a channel or `timeout` has passed; returns
    /// whether one did.
    pub fn wait_for_subscriber(&self, timeout: Duration) -> bool {
        let t0 = Instant::now();
        while self.subscriptions.0.load(Ordering::SeqCst) == 0 {
            if t0.elapsed() >= timeout {
                return false;
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        // the client subscribes to its channels one message after another
        std::thread::sleep(Duration::from_millis(200));
        true
    }

    /// Sends one message of topic index `topic` at log time `t_ns` to the subscribed clients.
    pub(crate) fn log(&self, topic: usize, t_ns: u64, data: &[u8]) {
        if let Some(ch) = self.channels.get(topic) {
            ch.log_with_meta(data, PartialMetadata::with_log_time(t_ns));
        }
    }
}

/// Messages queued per client before the oldest are dropped. The crate's default, 1024, is
/// about a tenth of a second of the main job's output (4 messages per sample at 10 kHz): a
/// Python client reading the run as it is computed fell behind and lost up to 7 % of the
/// messages. 65,536 messages of a few hundred bytes (field frames: tens of kB, 50 per
/// simulated second) bound the queue to tens of MB; beyond that a slow client still gets the
/// newest messages.
pub const MESSAGE_BACKLOG: usize = 65_536;

/// Longest wait for the server to close its connections at the end of a run: a client that
/// never reads (or an idle TCP connection that never completed a handshake) must not keep the
/// process alive (issue 15, item 4).
pub const SHUTDOWN_TIMEOUT: Duration = Duration::from_millis(800);

impl Drop for LiveServer {
    fn drop(&mut self) {
        if let Some(h) = self.handle.take() {
            // let the queued messages go out, then close the connections
            std::thread::sleep(Duration::from_millis(200));
            // The server's own shutdown waits for every connection; it runs on a helper
            // thread that is abandoned after SHUTDOWN_TIMEOUT (the process exits anyway).
            let (tx, rx) = std::sync::mpsc::channel();
            let spawned = std::thread::Builder::new()
                .name("dthsim-live-stop".into())
                .spawn(move || {
                    h.stop().wait_blocking();
                    let _ = tx.send(());
                });
            if spawned.is_ok() {
                let _ = rx.recv_timeout(SHUTDOWN_TIMEOUT);
            }
        }
    }
}
