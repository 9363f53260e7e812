//! One connection to a driver, owned by an I/O thread of its own: it sends the server's
//! heartbeats, forwards the driver's messages to the session thread, answers an emergency stop
//! at once, and declares the link lost when the driver goes silent (the server's watchdog).

use std::net::{TcpStream, ToSocketAddrs};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{self, Receiver, RecvTimeoutError, Sender};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use tungstenite::{Message, WebSocket};

use super::protocol::{DriverMessage, Hello, ServerMessage};

/// How a link times out. Every field has a default.
#[derive(Debug, Clone, PartialEq)]
pub struct LinkParams {
    /// Longest wait for the TCP connection and the WebSocket handshake, s (default `2`).
    pub connect_timeout: f64,
    /// Longest wait for the driver's hello, s (default `2`).
    pub hello_timeout: f64,
    /// The driver is declared lost after this long without a message, s (default `1.0`; a
    /// driver sends a heartbeat at least every `heartbeat_period` of its hello).
    pub silence_timeout: f64,
    /// Longest the I/O thread waits for the socket before it looks at its commands again, s
    /// (default `0.005`: an emergency stop leaves within about that).
    pub poll_period: f64,
}

impl Default for LinkParams {
    fn default() -> Self {
        Self {
            connect_timeout: 2.0,
            hello_timeout: 2.0,
            silence_timeout: 1.0,
            poll_period: 0.005,
        }
    }
}

/// What the session thread receives from a link.
#[derive(Debug, Clone, PartialEq)]
pub enum Incoming {
    /// A message of the driver (heartbeats are not forwarded).
    Message(DriverMessage),
    /// The link is gone, and why; nothing follows.
    Lost(String),
}

/// A command to the I/O thread.
enum Outgoing {
    Send(ServerMessage),
    /// Send `stop` at once and report when the driver's `stopped` arrives.
    Stop {
        reason: String,
        acknowledged: Sender<Instant>,
    },
}

/// A live connection to a driver.
pub struct Link {
    url: String,
    hello: Hello,
    commands: Sender<Outgoing>,
    incoming: Mutex<Receiver<Incoming>>,
    alive: Arc<AtomicBool>,
}

impl Link {
    /// Connects to the driver at `url` (`ws://HOST:PORT[/PATH]`), reads and checks its hello
    /// with `check`, and starts the I/O thread.
    pub fn connect(
        url: &str,
        params: &LinkParams,
        check: impl FnOnce(&Hello) -> Result<(), String>,
    ) -> Result<Link, String> {
        let mut ws = open(url, params)?;
        let hello = read_hello(&mut ws, params)?;
        if let Err(e) = check(&hello) {
            let _ = ws.close(None);
            return Err(e);
        }
        set_read_timeout(&ws, params.poll_period)?;
        let (commands, command_rx) = mpsc::channel();
        let (incoming_tx, incoming) = mpsc::channel();
        let alive = Arc::new(AtomicBool::new(true));
        let io = IoThread {
            ws,
            commands: command_rx,
            incoming: incoming_tx,
            alive: alive.clone(),
            heartbeat_period: Duration::from_secs_f64(hello.heartbeat_period.clamp(0.01, 1.0)),
            silence_timeout: Duration::from_secs_f64(params.silence_timeout),
            pending_stop: None,
        };
        std::thread::Builder::new()
            .name("driver-link".into())
            .spawn(move || io.run())
            .map_err(|e| format!("starting the link's thread: {e}"))?;
        Ok(Link {
            url: url.to_owned(),
            hello,
            commands,
            incoming: Mutex::new(incoming),
            alive,
        })
    }

    /// The driver's URL.
    pub fn url(&self) -> &str {
        &self.url
    }

    /// The driver's hello.
    pub fn hello(&self) -> &Hello {
        &self.hello
    }

    /// Whether the connection is still up.
    pub fn is_alive(&self) -> bool {
        self.alive.load(Ordering::SeqCst)
    }

    /// Sends `message`; an error when the link is gone.
    pub fn send(&self, message: ServerMessage) -> Result<(), String> {
        if !self.is_alive() {
            return Err(format!(
                "the connection to the driver at {} is lost",
                self.url
            ));
        }
        self.commands
            .send(Outgoing::Send(message))
            .map_err(|_| format!("the connection to the driver at {} is lost", self.url))
    }

    /// Drops messages left over from an earlier exchange (a late answer, a `stopped` of an idle
    /// arm), keeping a loss.
    pub fn drain(&self) -> Result<(), String> {
        let rx = self.incoming.lock().unwrap_or_else(|e| e.into_inner());
        while let Ok(m) = rx.try_recv() {
            if let Incoming::Lost(reason) = m {
                return Err(reason);
            }
        }
        Ok(())
    }

    /// The next message of the driver, waiting up to `timeout`; an error when the link is lost
    /// (the reason) or nothing but heartbeats came in time.
    pub fn recv(&self, timeout: Duration) -> Result<DriverMessage, String> {
        let rx = self.incoming.lock().unwrap_or_else(|e| e.into_inner());
        match rx.recv_timeout(timeout) {
            Ok(Incoming::Message(m)) => Ok(m),
            Ok(Incoming::Lost(reason)) => Err(reason),
            Err(RecvTimeoutError::Timeout) => Err(format!(
                "no answer from the driver at {} within {:.1} s",
                self.url,
                timeout.as_secs_f64()
            )),
            Err(RecvTimeoutError::Disconnected) => Err(format!(
                "the connection to the driver at {} is lost",
                self.url
            )),
        }
    }

    /// Sends `stop` ahead of anything queued; the receiver gets the instant the driver's
    /// `stopped` arrived.
    pub fn stop(&self, reason: &str) -> Option<Receiver<Instant>> {
        let (tx, rx) = mpsc::channel();
        let sent = self.is_alive()
            && self
                .commands
                .send(Outgoing::Stop {
                    reason: reason.to_owned(),
                    acknowledged: tx,
                })
                .is_ok();
        sent.then_some(rx)
    }

    /// Closes the connection (the I/O thread ends).
    pub fn close(&self) {
        self.alive.store(false, Ordering::SeqCst);
    }
}

impl Drop for Link {
    fn drop(&mut self) {
        self.close();
    }
}

fn open(url: &str, params: &LinkParams) -> Result<WebSocket<TcpStream>, String> {
    let rest = url
        .strip_prefix("ws://")
        .ok_or_else(|| format!("driver URL {url:?} does not start with ws://"))?;
    let host_port = rest.split('/').next().unwrap_or(rest);
    let timeout = Duration::from_secs_f64(params.connect_timeout);
    let addr = host_port
        .to_socket_addrs()
        .map_err(|e| format!("driver address {host_port:?}: {e}"))?
        .next()
        .ok_or_else(|| format!("driver address {host_port:?} resolves to nothing"))?;
    let stream = TcpStream::connect_timeout(&addr, timeout)
        .map_err(|e| format!("cannot reach the driver at {url}: {e}"))?;
    stream
        .set_read_timeout(Some(timeout))
        .and_then(|_| stream.set_write_timeout(Some(timeout)))
        .and_then(|_| stream.set_nodelay(true))
        .map_err(|e| format!("driver socket: {e}"))?;
    let (ws, _) = tungstenite::client(url, stream)
        .map_err(|e| format!("WebSocket handshake with the driver at {url}: {e}"))?;
    Ok(ws)
}

fn read_hello(ws: &mut WebSocket<TcpStream>, params: &LinkParams) -> Result<Hello, String> {
    let deadline = Instant::now() + Duration::from_secs_f64(params.hello_timeout);
    loop {
        if Instant::now() > deadline {
            return Err("the driver sent no hello".into());
        }
        match ws.read() {
            Ok(Message::Text(text)) => {
                return DriverMessage::parse_hello(text.as_str()).map_err(|e| e.to_string());
            }
            Ok(Message::Close(_)) => return Err("the driver closed before its hello".into()),
            Ok(Message::Binary(_)) => {
                return Err("the driver sent a binary frame; the protocol is JSON text".into());
            }
            Ok(_) => continue,
            Err(e) if is_timeout(&e) => return Err("the driver sent no hello".into()),
            Err(e) => return Err(format!("reading the driver's hello: {e}")),
        }
    }
}

fn set_read_timeout(ws: &WebSocket<TcpStream>, seconds: f64) -> Result<(), String> {
    ws.get_ref()
        .set_read_timeout(Some(Duration::from_secs_f64(seconds.max(0.001))))
        .map_err(|e| format!("driver socket: {e}"))
}

/// Whether a read failed only because nothing arrived within the socket's timeout.
pub(crate) fn is_timeout(e: &tungstenite::Error) -> bool {
    matches!(e, tungstenite::Error::Io(io) if matches!(io.kind(),
        std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut))
}

struct IoThread {
    ws: WebSocket<TcpStream>,
    commands: Receiver<Outgoing>,
    incoming: Sender<Incoming>,
    alive: Arc<AtomicBool>,
    heartbeat_period: Duration,
    silence_timeout: Duration,
    pending_stop: Option<Sender<Instant>>,
}

impl IoThread {
    fn run(mut self) {
        let opened = Instant::now();
        let mut last_heard = Instant::now();
        let mut next_heartbeat = Instant::now();
        let reason = loop {
            if !self.alive.load(Ordering::SeqCst) {
                let _ = self.ws.close(None);
                break "the link was closed".to_owned();
            }
            if let Err(e) = self.send_commands() {
                break e;
            }
            if Instant::now() >= next_heartbeat {
                let beat = ServerMessage::Heartbeat {
                    time: opened.elapsed().as_secs_f64(),
                };
                if let Err(e) = self.write(&beat) {
                    break e;
                }
                next_heartbeat += self.heartbeat_period;
            }
            match self.ws.read() {
                Ok(Message::Text(text)) => {
                    last_heard = Instant::now();
                    match DriverMessage::parse(text.as_str()) {
                        Ok(DriverMessage::Heartbeat { .. }) => {}
                        Ok(m) => {
                            if let (DriverMessage::Stopped { .. }, Some(ack)) =
                                (&m, self.pending_stop.take())
                            {
                                let _ = ack.send(last_heard);
                            }
                            let _ = self.incoming.send(Incoming::Message(m));
                        }
                        Err(e) => {
                            let _ = self.ws.close(None);
                            break format!("the driver broke the protocol: {e}");
                        }
                    }
                }
                Ok(Message::Binary(_)) => {
                    break "the driver sent a binary frame; the protocol is JSON text".into();
                }
                Ok(Message::Close(_)) => break "the driver closed the connection".into(),
                Ok(_) => last_heard = Instant::now(),
                Err(e) if is_timeout(&e) => {}
                Err(e) => break format!("the connection to the driver failed: {e}"),
            }
            let silent = last_heard.elapsed();
            if silent > self.silence_timeout {
                let _ = self.ws.close(None);
                break format!(
                    "the driver went silent (nothing for {:.2} s, watchdog {:.2} s)",
                    silent.as_secs_f64(),
                    self.silence_timeout.as_secs_f64()
                );
            }
        };
        tracing::warn!("driver link ended: {reason}");
        self.alive.store(false, Ordering::SeqCst);
        let _ = self.incoming.send(Incoming::Lost(reason));
    }

    /// Sends every queued command, a stop first.
    fn send_commands(&mut self) -> Result<(), String> {
        let queued: Vec<Outgoing> = self.commands.try_iter().collect();
        let (stops, sends): (Vec<_>, Vec<_>) = queued
            .into_iter()
            .partition(|c| matches!(c, Outgoing::Stop { .. }));
        for command in stops.into_iter().chain(sends) {
            match command {
                Outgoing::Send(m) => self.write(&m)?,
                Outgoing::Stop {
                    reason,
                    acknowledged,
                } => {
                    self.write(&ServerMessage::Stop { reason })?;
                    self.pending_stop = Some(acknowledged);
                }
            }
        }
        Ok(())
    }

    fn write(&mut self, m: &ServerMessage) -> Result<(), String> {
        self.ws
            .send(Message::text(m.to_text()))
            .map_err(|e| format!("sending to the driver failed: {e}"))
    }
}
