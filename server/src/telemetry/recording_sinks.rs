//! Where a session recording streams besides its `.rrd` file: a gRPC server of its own that
//! viewers (the web viewer under `/viewer/`, a native `rerun`) connect to, and optionally a
//! running native viewer it pushes to. Ports, memory and the number of servers are bounded here.

use std::net::{IpAddr, Ipv4Addr, SocketAddr, TcpListener, TcpStream};
use std::path::Path;
use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

use rerun::external::re_uri::{ProxyUri, RedapUri};
use rerun::grpc_server::GrpcServerSink;
use rerun::log::LogMsg;
use rerun::sink::{FileSink, GrpcSink, GrpcSinkConnectionState, LogSink, SinkFlushError};

/// The gRPC server each session recording hosts.
#[derive(Debug, Clone)]
pub struct GrpcOptions {
    /// Address the servers listen on. Default 127.0.0.1 (loopback only, like the HTTP server).
    pub bind_ip: IpAddr,
    /// First port tried; each session takes the first free one from here, at most
    /// [`PORT_SPAN`] above it. 0 (the default) lets the OS choose a free port per session.
    pub port_base: u16,
    /// History one server keeps for viewers that connect later, in bytes; past it the oldest
    /// trials are dropped from the stream (the `.rrd` keeps everything). Default 64 MiB
    /// (about 250 trials at ~250 kB a trial).
    pub memory_limit_bytes: u64,
    /// Most servers alive at once; sessions beyond it record to their file only and have no
    /// `rerun_url`. Default 32, so the servers' histories stay under 2 GiB together.
    pub max_servers: usize,
    /// Origins besides localhost, 127.0.0.1 and rerun.io that a web viewer may connect from
    /// (glob patterns such as `http://lab-pc:8080`; needed when the dashboard is opened under
    /// another host name). Default none.
    pub cors_allowed_origins: Vec<String>,
}

impl Default for GrpcOptions {
    fn default() -> Self {
        Self {
            bind_ip: IpAddr::V4(Ipv4Addr::LOCALHOST),
            port_base: 0,
            memory_limit_bytes: 64 * 1024 * 1024,
            max_servers: 32,
            cors_allowed_origins: Vec::new(),
        }
    }
}

/// How far above [`GrpcOptions::port_base`] a free port is looked for.
pub const PORT_SPAN: u16 = 1000;

/// How long a new server may take to start listening before it counts as failed.
const LISTEN_TIMEOUT: Duration = Duration::from_secs(3);

/// A `rerun+http://HOST:PORT/proxy` address of a running viewer (checked on parse).
#[derive(Debug, Clone)]
pub struct ViewerUrl(ProxyUri);

impl std::str::FromStr for ViewerUrl {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.parse::<RedapUri>() {
            Ok(RedapUri::Proxy(uri)) => Ok(Self(uri)),
            Ok(_) => Err(format!(
                "{s:?} is not a viewer's proxy address (rerun+http://HOST:PORT/proxy)"
            )),
            Err(e) => Err(format!("{s:?}: {e}")),
        }
    }
}

impl std::fmt::Display for ViewerUrl {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        std::fmt::Display::fmt(&self.0, f)
    }
}

/// The sinks every session recording gets besides its file; shared by all sessions of a
/// process (it counts their gRPC servers). The default is the file alone.
#[derive(Debug, Clone, Default)]
pub struct RecordingSinks {
    grpc: Option<GrpcOptions>,
    connect: Option<ViewerUrl>,
    live_servers: Arc<AtomicUsize>,
}

/// A session recording's gRPC server while it is alive: where viewers connect, and its place
/// among [`GrpcOptions::max_servers`] (given back on drop).
#[derive(Debug)]
pub struct GrpcLease {
    url: String,
    live_servers: Arc<AtomicUsize>,
}

impl GrpcLease {
    /// `rerun+http://HOST:PORT/proxy`.
    pub fn url(&self) -> &str {
        &self.url
    }
}

/// The sinks a recording logs to.
pub(super) type Sinks = Vec<Box<dyn LogSink>>;

impl Drop for GrpcLease {
    fn drop(&mut self) {
        self.live_servers.fetch_sub(1, Ordering::SeqCst);
    }
}

impl RecordingSinks {
    /// A gRPC server per session (`grpc`), and a push to the viewer at `connect`.
    pub fn new(grpc: Option<GrpcOptions>, connect: Option<ViewerUrl>) -> Self {
        Self {
            grpc,
            connect,
            live_servers: Arc::default(),
        }
    }

    /// gRPC servers alive now.
    pub fn live_servers(&self) -> usize {
        self.live_servers.load(Ordering::SeqCst)
    }

    /// The sinks of one recording: the file at `path`, a gRPC server when enabled and one is
    /// free (else the recording goes without, logged), the push to a viewer when asked.
    pub(super) fn open(
        &self,
        path: &Path,
        session: &str,
    ) -> anyhow::Result<(Sinks, Option<GrpcLease>)> {
        let mut sinks: Sinks = vec![Box::new(FileSink::new(path)?)];
        let mut lease = None;
        if let Some(options) = &self.grpc {
            match self.serve(options) {
                Ok((sink, l)) => {
                    tracing::info!(session, url = l.url(), "recording served over gRPC");
                    sinks.push(Box::new(sink));
                    lease = Some(l);
                }
                Err(e) => tracing::warn!(session, "recording not served over gRPC: {e}"),
            }
        }
        if let Some(url) = &self.connect {
            sinks.push(Box::new(ViewerPush::new(url)));
        }
        Ok((sinks, lease))
    }

    /// Starts a gRPC server on a free port and waits until it listens.
    fn serve(&self, options: &GrpcOptions) -> Result<(GrpcServerSink, GrpcLease), String> {
        let taken = self.live_servers.fetch_add(1, Ordering::SeqCst);
        // The lease exists from here so that every early return gives the place back.
        let mut lease = GrpcLease {
            url: String::new(),
            live_servers: self.live_servers.clone(),
        };
        if taken >= options.max_servers {
            return Err(format!(
                "{} gRPC servers are running already (the limit)",
                options.max_servers
            ));
        }
        let server_options = rerun::ServerOptions {
            playback_behavior: rerun::PlaybackBehavior::OldestFirst,
            memory_limit: rerun::MemoryLimit::from_bytes(options.memory_limit_bytes),
            cors_allowed_origins: options.cors_allowed_origins.clone(),
        };
        // The sink binds in a thread of its own and only logs a failure, so a port is probed
        // first and the server is watched until it accepts; another process can still take
        // the port in between, hence a few tries.
        let mut last = String::from("no free port");
        for _ in 0..3 {
            let port = free_port(options)?;
            let host = match options.bind_ip {
                IpAddr::V6(ip) => format!("[{ip}]"),
                IpAddr::V4(ip) => ip.to_string(),
            };
            let sink = GrpcServerSink::new(&host, port, server_options.clone())
                .map_err(|e| format!("bind address {host}:{port}: {e}"))?;
            let reach = SocketAddr::new(reachable_ip(options.bind_ip), port);
            if listens(reach) {
                lease.url = format!("rerun+http://{reach}/proxy");
                return Ok((sink, lease));
            }
            last = format!("the server on {reach} did not start listening");
        }
        Err(last)
    }
}

/// A push to a running viewer that never fails or stalls the recording. Rerun's client holds
/// what it is sent in a queue of 100 messages that it drains only while connected, retrying a
/// missing viewer every 100 ms — so a closed viewer would block every trial. Messages go to it
/// only while it is connected and are dropped otherwise (counted, logged once); the file goes on.
struct ViewerPush {
    sink: GrpcSink,
    url: String,
    dropped: AtomicUsize,
}

/// How long opening a recording waits for the viewer pushed to, so that a viewer that is
/// already running gets the blueprint and the scene.
const PUSH_CONNECT_TIMEOUT: Duration = Duration::from_secs(1);

/// The longest a flush waits for the viewer pushed to.
const PUSH_FLUSH_TIMEOUT: Duration = Duration::from_secs(2);

impl ViewerPush {
    fn new(url: &ViewerUrl) -> Self {
        let sink = GrpcSink::new(url.0.clone());
        let deadline = Instant::now() + PUSH_CONNECT_TIMEOUT;
        while !matches!(sink.status(), GrpcSinkConnectionState::Connected)
            && Instant::now() < deadline
        {
            std::thread::sleep(Duration::from_millis(10));
        }
        Self {
            sink,
            url: url.to_string(),
            dropped: AtomicUsize::new(0),
        }
    }

    fn connected(&self) -> bool {
        let connected = matches!(self.sink.status(), GrpcSinkConnectionState::Connected);
        if !connected && self.dropped.fetch_add(1, Ordering::SeqCst) == 0 {
            tracing::warn!(url = %self.url, "the viewer pushed to is not connected: its messages are dropped until it is");
        }
        connected
    }
}

impl LogSink for ViewerPush {
    fn send(&self, msg: LogMsg) {
        if self.connected() {
            self.sink.send(msg);
        }
    }

    fn send_all(&self, messages: Vec<LogMsg>) {
        if self.connected() {
            self.sink.send_all(messages);
        }
    }

    fn flush_blocking(&self, timeout: Duration) -> Result<(), SinkFlushError> {
        if matches!(self.sink.status(), GrpcSinkConnectionState::Connected)
            && let Err(e) = self.sink.flush_blocking(timeout.min(PUSH_FLUSH_TIMEOUT))
        {
            tracing::debug!(url = %self.url, "flushing to the viewer pushed to: {e}");
        }
        Ok(())
    }

    fn default_batcher_config(&self) -> rerun::log::ChunkBatcherConfig {
        self.sink.default_batcher_config()
    }
}

/// The first free port from the base (or one the OS picks for base 0).
fn free_port(options: &GrpcOptions) -> Result<u16, String> {
    let ip = options.bind_ip;
    if options.port_base == 0 {
        return TcpListener::bind((ip, 0))
            .and_then(|l| l.local_addr())
            .map(|a| a.port())
            .map_err(|e| format!("no free port on {ip}: {e}"));
    }
    let last = options.port_base.saturating_add(PORT_SPAN - 1);
    (options.port_base..=last)
        .find(|&p| TcpListener::bind((ip, p)).is_ok())
        .ok_or_else(|| format!("no free port on {ip} in {}..={last}", options.port_base))
}

/// Where a client on this machine reaches a server bound to `ip` (loopback for "any").
fn reachable_ip(ip: IpAddr) -> IpAddr {
    match ip {
        IpAddr::V4(v4) if v4.is_unspecified() => IpAddr::V4(Ipv4Addr::LOCALHOST),
        IpAddr::V6(v6) if v6.is_unspecified() => IpAddr::V6(std::net::Ipv6Addr::LOCALHOST),
        other => other,
    }
}

/// Whether a TCP connection to `addr` succeeds within [`LISTEN_TIMEOUT`].
fn listens(addr: SocketAddr) -> bool {
    let deadline = Instant::now() + LISTEN_TIMEOUT;
    while Instant::now() < deadline {
        if TcpStream::connect_timeout(&addr, Duration::from_millis(200)).is_ok() {
            return true;
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    false
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_viewer_url_must_be_a_proxy_address() {
        let ok: ViewerUrl = "rerun+http://127.0.0.1:9876/proxy".parse().unwrap();
        assert_eq!(ok.to_string(), "rerun+http://127.0.0.1:9876/proxy");
        assert!("http://127.0.0.1:9876".parse::<ViewerUrl>().is_err());
        assert!("not a url".parse::<ViewerUrl>().is_err());
    }

    #[test]
    fn a_push_to_a_closed_viewer_neither_blocks_nor_fails_the_file() {
        // Port 9 (discard) has no Rerun viewer on this machine.
        let sinks = RecordingSinks::new(None, "rerun+http://127.0.0.1:9/proxy".parse().ok());
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("p.rrd");
        let (sinks, _) = sinks.open(&path, "p").unwrap();
        let rec = rerun::RecordingStreamBuilder::new("grasplab")
            .set_sinks(sinks)
            .unwrap();
        // More messages (a chunk per entity) than Rerun's client queue holds (100): before they
        // were dropped while unconnected, the 101st blocked the stream and the flush timed out.
        for k in 0..300 {
            rec.log(format!("trial/k{k}"), &rerun::Scalars::single(f64::from(k)))
                .unwrap();
        }
        rec.flush_with_timeout(Duration::from_secs(30))
            .expect("the stream is not stuck behind the viewer");
        assert!(std::fs::metadata(&path).unwrap().len() > 1000);
    }

    #[test]
    fn servers_listen_where_their_url_says_and_the_limit_holds() {
        let sinks = RecordingSinks::new(
            Some(GrpcOptions {
                max_servers: 1,
                ..GrpcOptions::default()
            }),
            None,
        );
        let dir = tempfile::tempdir().unwrap();
        let (first, lease) = sinks.open(&dir.path().join("a.rrd"), "a").unwrap();
        let lease = lease.expect("one server is allowed");
        assert_eq!(first.len(), 2);
        let addr: SocketAddr = lease
            .url()
            .strip_prefix("rerun+http://")
            .and_then(|s| s.strip_suffix("/proxy"))
            .unwrap()
            .parse()
            .unwrap();
        assert!(TcpStream::connect(addr).is_ok());
        let (second, none) = sinks.open(&dir.path().join("b.rrd"), "b").unwrap();
        assert!(none.is_none(), "the second server is over the limit");
        assert_eq!(second.len(), 1);
        assert_eq!(sinks.live_servers(), 1);
        drop((first, lease));
        assert_eq!(sinks.live_servers(), 0);
        let (_third, again) = sinks.open(&dir.path().join("c.rrd"), "c").unwrap();
        assert!(again.is_some(), "a dropped server gives its place back");
    }
}
