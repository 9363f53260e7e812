//! The reference driver: the driver protocol served from the built-in simulator, one server
//! connection at a time, with the driver's watchdog (no message from the server for
//! `watchdog_timeout` stops the arm and closes the connection). `grasplab driver --sim` runs it.

use std::net::{TcpListener, TcpStream};
use std::sync::Arc;
use std::sync::mpsc::{self, Receiver, TryRecvError};
use std::time::{Duration, Instant};

use nalgebra::Isometry3;
use tungstenite::{Message, WebSocket};

use super::link::is_timeout;
use super::protocol::{
    DriverMessage, ExecuteMsg, Hello, JointLimitsMsg, ObservationMsg, PROTOCOL_VERSION,
    ProtocolError, ServerMessage, Setpoint,
};
use crate::motion::Plan;
use crate::robot::interface::{Robot, RobotError};
use crate::robot::reach::JointPath;
use crate::robot::sim::SimRobot;
use crate::robot::trial::TrialOutcome;

/// How the reference driver runs. Every field has a default.
#[derive(Debug, Clone, PartialEq)]
pub struct DriverParams {
    /// Rate of the set-point stream it asks for, Hz (default `100`, the planner's rate).
    pub setpoint_rate: f64,
    /// Period of its heartbeats, s (default `0.1`).
    pub heartbeat_period: f64,
    /// Silence from the server after which it stops the arm, s (default `0.5`).
    pub watchdog_timeout: f64,
    /// Withhold the measured reward (`reward: null` in every `result`, the lift measurements
    /// kept), as a lab whose operator judges each trial would, so that the operator's path can
    /// be tested end to end (default `false`).
    pub operator_reward: bool,
    /// Answer `observe` with the cameras' raw ECVDs only (no pose), so that the server
    /// estimates the pose (default `false`).
    pub raw_ecvds: bool,
}

impl Default for DriverParams {
    fn default() -> Self {
        Self {
            setpoint_rate: 100.0,
            heartbeat_period: 0.1,
            watchdog_timeout: 0.5,
            operator_reward: false,
            raw_ecvds: false,
        }
    }
}

/// Serves `robot` on `listener` until the process ends: every accepted connection in turn.
pub fn serve(listener: TcpListener, robot: Arc<SimRobot>, urdf: String, params: DriverParams) {
    let hello = hello_of(&robot, urdf, &params);
    for stream in listener.incoming() {
        let stream = match stream {
            Ok(s) => s,
            Err(e) => {
                tracing::warn!("accepting a connection: {e}");
                continue;
            }
        };
        let peer = stream
            .peer_addr()
            .map_or_else(|_| "?".into(), |a| a.to_string());
        tracing::info!(%peer, "server connected");
        match Connection::open(stream, robot.clone(), &hello, &params) {
            Ok(c) => {
                let reason = c.run();
                tracing::warn!(%peer, "connection ended: {reason}");
            }
            Err(e) => tracing::warn!(%peer, "handshake failed: {e}"),
        }
    }
}

/// The hello of a simulated robot.
pub fn hello_of(robot: &SimRobot, urdf: String, params: &DriverParams) -> Hello {
    let model = robot.model();
    let arm_joints = robot
        .safety()
        .joints()
        .iter()
        .map(JointLimitsMsg::from)
        .collect();
    let hand = model.hand();
    let hand_joints = hand
        .spread()
        .iter()
        .filter(|s| s.mimic_of.is_none())
        .map(|s| s.name.clone())
        .chain(hand.fingers().iter().map(|f| f.proximal.clone()))
        .collect();
    Hello {
        protocol: PROTOCOL_VERSION,
        robot: model.urdf().name.clone(),
        urdf,
        arm_joints,
        hand_joints,
        home: robot.home().to_vec(),
        setpoint_rate: params.setpoint_rate,
        heartbeat_period: params.heartbeat_period,
        watchdog_timeout: params.watchdog_timeout,
        lift_height: robot.params().lift_height,
    }
}

/// A motion being received.
struct Incoming {
    header: ExecuteMsg,
    points: Vec<Setpoint>,
    next_seq: u64,
}

/// Work running on a thread of its own (observing or a trial), so that heartbeats and stops
/// are served meanwhile.
enum Job {
    Observe(Receiver<DriverMessage>),
    Trial(u64, Receiver<DriverMessage>),
}

struct Connection<'a> {
    ws: WebSocket<TcpStream>,
    robot: Arc<SimRobot>,
    params: &'a DriverParams,
    incoming: Option<Incoming>,
    job: Option<Job>,
    /// Set by a stop; motion is refused until the next reset.
    stopped: bool,
}

impl<'a> Connection<'a> {
    fn open(
        stream: TcpStream,
        robot: Arc<SimRobot>,
        hello: &Hello,
        params: &'a DriverParams,
    ) -> Result<Self, String> {
        stream
            .set_nodelay(true)
            .map_err(|e| format!("socket: {e}"))?;
        let mut ws = tungstenite::accept(stream).map_err(|e| e.to_string())?;
        ws.send(Message::text(DriverMessage::Hello(hello.clone()).to_text()))
            .map_err(|e| e.to_string())?;
        ws.get_ref()
            .set_read_timeout(Some(Duration::from_millis(5)))
            .map_err(|e| format!("socket: {e}"))?;
        Ok(Self {
            ws,
            robot,
            params,
            incoming: None,
            job: None,
            stopped: false,
        })
    }

    /// Serves the connection until it ends; returns why.
    fn run(mut self) -> String {
        let opened = Instant::now();
        let heartbeat = Duration::from_secs_f64(self.params.heartbeat_period);
        let watchdog = Duration::from_secs_f64(self.params.watchdog_timeout);
        let mut next_heartbeat = Instant::now();
        let mut last_heard = Instant::now();
        loop {
            if Instant::now() >= next_heartbeat {
                let beat = DriverMessage::Heartbeat {
                    time: opened.elapsed().as_secs_f64(),
                };
                if let Err(e) = self.send(beat) {
                    return e;
                }
                next_heartbeat += heartbeat;
            }
            if let Err(e) = self.poll_job() {
                return e;
            }
            match self.ws.read() {
                Ok(Message::Text(text)) => {
                    last_heard = Instant::now();
                    let result = match ServerMessage::parse(text.as_str()) {
                        Ok(m) => self.handle(m),
                        Err(e) => self.send(DriverMessage::Error {
                            message: e.to_string(),
                            trial: None,
                        }),
                    };
                    if let Err(e) = result {
                        return e;
                    }
                }
                Ok(Message::Close(_)) => {
                    self.stop_arm("the server closed the connection");
                    return "the server closed the connection".into();
                }
                Ok(_) => last_heard = Instant::now(),
                Err(e) if is_timeout(&e) => {}
                Err(e) => {
                    self.stop_arm("the connection failed");
                    return format!("the connection failed: {e}");
                }
            }
            if last_heard.elapsed() > watchdog {
                let reason = format!(
                    "watchdog: no heartbeat from the server for {:.2} s",
                    last_heard.elapsed().as_secs_f64()
                );
                self.stop_arm(&reason);
                let _ = self.send(DriverMessage::Stopped {
                    reason: reason.clone(),
                });
                let _ = self.ws.close(None);
                return reason;
            }
        }
    }

    fn send(&mut self, m: DriverMessage) -> Result<(), String> {
        self.ws
            .send(Message::text(m.to_text()))
            .map_err(|e| format!("sending to the server failed: {e}"))
    }

    /// Stops the arm: the running trial is abandoned (its result is never sent) and the motion
    /// being received dropped. In simulation the world of an abandoned trial is discarded.
    fn stop_arm(&mut self, reason: &str) {
        if self.job.is_some() || self.incoming.is_some() {
            tracing::warn!("arm stopped: {reason}");
        }
        self.job = None;
        self.incoming = None;
        self.stopped = true;
    }

    fn handle(&mut self, m: ServerMessage) -> Result<(), String> {
        match m {
            ServerMessage::Heartbeat { .. } => Ok(()),
            ServerMessage::Stop { reason } => {
                self.stop_arm(&reason);
                self.send(DriverMessage::Stopped { reason })
            }
            ServerMessage::Reset { seed } => {
                self.job = None;
                self.incoming = None;
                self.stopped = false;
                match self.robot.reset(seed) {
                    Ok(()) => self.send(DriverMessage::Ready { seed }),
                    Err(e) => self.send(DriverMessage::Error {
                        message: e.to_string(),
                        trial: None,
                    }),
                }
            }
            ServerMessage::Observe => {
                let (tx, rx) = mpsc::channel();
                let robot = self.robot.clone();
                let raw = self.params.raw_ecvds;
                std::thread::spawn(move || {
                    let answer = if raw {
                        DriverMessage::Observation(ObservationMsg::raw(&robot.camera_cloud()))
                    } else {
                        match robot.observe() {
                            Ok(o) => DriverMessage::Observation(ObservationMsg::of(&o)),
                            Err(e) => DriverMessage::Error {
                                message: e.to_string(),
                                trial: None,
                            },
                        }
                    };
                    let _ = tx.send(answer);
                });
                self.job = Some(Job::Observe(rx));
                Ok(())
            }
            ServerMessage::Execute(header) => {
                if self.stopped {
                    return self.send(DriverMessage::Error {
                        message: "the arm is stopped: send reset first".into(),
                        trial: Some(header.trial),
                    });
                }
                self.incoming = Some(Incoming {
                    points: Vec::with_capacity(header.count),
                    header,
                    next_seq: 0,
                });
                Ok(())
            }
            ServerMessage::Setpoints {
                trial,
                seq,
                points,
                last,
            } => self.receive(trial, seq, points, last),
        }
    }

    fn receive(
        &mut self,
        trial: u64,
        seq: u64,
        points: Vec<Setpoint>,
        last: bool,
    ) -> Result<(), String> {
        let Some(incoming) = self.incoming.as_mut().filter(|i| i.header.trial == trial) else {
            return self.send(DriverMessage::Error {
                message: format!("set-points of trial {trial} without its execute"),
                trial: Some(trial),
            });
        };
        if seq != incoming.next_seq {
            let expected = incoming.next_seq;
            self.incoming = None;
            return self.send(DriverMessage::Error {
                message: format!("chunk {seq} arrived where chunk {expected} was due"),
                trial: Some(trial),
            });
        }
        incoming.next_seq += 1;
        incoming.points.extend(points);
        self.send(DriverMessage::Ack { trial, seq })?;
        if !last {
            return Ok(());
        }
        let incoming = self.incoming.take().expect("checked above");
        match self.start_trial(incoming) {
            Ok(job) => {
                self.job = Some(job);
                Ok(())
            }
            Err(message) => self.send(DriverMessage::Error {
                message,
                trial: Some(trial),
            }),
        }
    }

    /// Rebuilds the plan and joint path from the stream and runs the trial on a thread.
    fn start_trial(&self, incoming: Incoming) -> Result<Job, String> {
        let Incoming { header, points, .. } = incoming;
        if points.len() != header.count || points.len() < 2 {
            return Err(format!(
                "{} set-points received, {} announced (at least 2 needed)",
                points.len(),
                header.count
            ));
        }
        let world_from_base = self.robot.scene().world_from_robot_base();
        let chain = self.robot.model().arm();
        if let Some(k) = points.iter().position(|p| p.arm.len() != chain.dof()) {
            return Err(format!(
                "set-point {k} has {} arm angles, the arm {} joints",
                points[k].arm.len(),
                chain.dof()
            ));
        }
        let plan = Plan {
            times: points.iter().map(|p| p.t).collect(),
            world_from_hand: points
                .iter()
                .map(|p| world_from_base * chain.base_from_hand(&p.arm))
                .collect(),
            finger_angles: points.iter().map(|p| p.hand[1..].to_vec()).collect(),
            spread: points[0].hand[0],
            finger_goals: Vec::new(),
            world_from_task: nalgebra::Rotation3::identity(),
            duration: points[points.len() - 1].t - points[0].t,
        };
        let reach = JointPath {
            q: points.into_iter().map(|p| p.arm).collect(),
            max_residual: 0.0,
        };
        let unreactive = header
            .unreactive
            .map(|u| plan_of(&u))
            .transpose()
            .map_err(|e| e.to_string())?;
        let (tx, rx) = mpsc::channel();
        let robot = self.robot.clone();
        let trial = header.trial;
        let withhold = self.params.operator_reward;
        std::thread::spawn(move || {
            let result: Result<TrialOutcome, RobotError> =
                robot.execute_setpoints(&plan, &reach, unreactive.as_ref());
            let answer = match result {
                Ok(mut outcome) => {
                    // The measured reward is dropped, not sent: the operator judges alone.
                    if withhold {
                        outcome.awaits_operator = true;
                        outcome.reward = 0.0;
                    }
                    DriverMessage::Result {
                        trial,
                        outcome: Box::new(outcome),
                    }
                }
                Err(e) => DriverMessage::Error {
                    message: e.to_string(),
                    trial: Some(trial),
                },
            };
            let _ = tx.send(answer);
        });
        Ok(Job::Trial(trial, rx))
    }

    /// Sends a finished job's answer.
    fn poll_job(&mut self) -> Result<(), String> {
        let rx = match &self.job {
            Some(Job::Observe(rx)) | Some(Job::Trial(_, rx)) => rx,
            None => return Ok(()),
        };
        match rx.try_recv() {
            Ok(answer) => {
                self.job = None;
                self.send(answer)
            }
            Err(TryRecvError::Empty) => Ok(()),
            Err(TryRecvError::Disconnected) => {
                let trial = match self.job.take() {
                    Some(Job::Trial(t, _)) => Some(t),
                    _ => None,
                };
                self.send(DriverMessage::Error {
                    message: "the simulator failed".into(),
                    trial,
                })
            }
        }
    }
}

/// A hand path message as a plan.
fn plan_of(path: &super::protocol::HandPathMsg) -> Result<Plan, ProtocolError> {
    let world_from_hand = path
        .world_from_hand
        .iter()
        .map(|p| p.pose())
        .collect::<Result<Vec<Isometry3<f64>>, _>>()?;
    Ok(Plan {
        times: path.times.clone(),
        world_from_hand,
        finger_angles: path.fingers.iter().map(|f| f.to_vec()).collect(),
        spread: path.spread,
        finger_goals: Vec::new(),
        world_from_task: nalgebra::Rotation3::identity(),
        duration: path.times.last().copied().unwrap_or(0.0)
            - path.times.first().copied().unwrap_or(0.0),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::sim::SimParams;
    use crate::scene::{SceneLibrary, SceneName};

    /// The driver-side half of the watchdog: a server that resets the robot and then falls
    /// silent (a crashed process, a pulled cable) gets the arm stopped, a `stopped` naming the
    /// watchdog, and the connection closed — and heartbeats until then.
    #[test]
    fn the_driver_stops_the_arm_and_hangs_up_when_the_server_falls_silent() {
        let name = SceneName::new("wooden-box").unwrap();
        let scene = SceneLibrary::shipped().load(&name).unwrap().scene;
        let robot = Arc::new(SimRobot::new(scene, SimParams::default(), 1).unwrap());
        let listener = TcpListener::bind("127.0.0.1:0").unwrap();
        let addr = listener.local_addr().unwrap();
        let params = DriverParams {
            watchdog_timeout: 0.3,
            ..DriverParams::default()
        };
        std::thread::spawn(move || serve(listener, robot, String::new(), params));
        let (mut ws, _) = tungstenite::connect(format!("ws://{addr}")).unwrap();
        let first = ws.read().unwrap();
        let hello = DriverMessage::parse_hello(first.to_text().unwrap()).unwrap();
        assert_eq!(hello.watchdog_timeout, 0.3);
        ws.send(Message::text(ServerMessage::Reset { seed: 2 }.to_text()))
            .unwrap();
        let silent_since = Instant::now();
        let (mut ready, mut heartbeats, mut stopped) = (false, 0, None);
        while stopped.is_none() {
            assert!(
                silent_since.elapsed() < Duration::from_secs(10),
                "no stopped after 10 s of silence"
            );
            let text = match ws.read() {
                Ok(Message::Text(t)) => t,
                Ok(_) => continue,
                Err(e) => panic!("the connection ended before a stopped: {e}"),
            };
            match DriverMessage::parse(text.as_str()).unwrap() {
                DriverMessage::Ready { seed: 2 } => ready = true,
                DriverMessage::Heartbeat { .. } => heartbeats += 1,
                DriverMessage::Stopped { reason } => {
                    stopped = Some((reason, silent_since.elapsed().as_secs_f64()));
                }
                other => panic!("unexpected {other:?}"),
            }
        }
        let (reason, after) = stopped.unwrap();
        assert!(ready, "the reset was answered");
        assert!(reason.contains("watchdog"), "{reason}");
        assert!(after >= 0.3, "stopped after {after} s of silence");
        assert!(
            heartbeats >= 2,
            "{heartbeats} heartbeats while the server was silent"
        );
        // Then the driver hangs up.
        loop {
            match ws.read() {
                Ok(Message::Close(_)) | Err(_) => break,
                Ok(_) => {}
            }
        }
    }
}
