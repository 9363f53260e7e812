//! The Rerun options of `grasplab serve`: a gRPC server per session (on by default) with its
//! port, memory and count limits, and a running viewer to push every session to.

use std::net::IpAddr;

use grasplab::telemetry::{GrpcOptions, RecordingSinks, ViewerUrl};

/// Where session recordings stream besides their `.rrd` files.
#[derive(Debug, Clone, clap::Args)]
pub struct RerunSinkArgs {
    /// Serve each session's recording over gRPC on the server's host (its `rerun_url`, which
    /// the web viewer under /viewer/ opens); `--rerun-grpc false` records to files only.
    #[arg(long, default_value_t = true, action = clap::ArgAction::Set)]
    pub rerun_grpc: bool,
    /// First port of the sessions' gRPC servers (each takes the first free one at most 1000
    /// above, and below 65536); 0 lets the OS pick a free port per session.
    #[arg(long, default_value_t = 0)]
    pub rerun_grpc_port_base: u16,
    /// History one gRPC server keeps for viewers that connect later, MiB (older trials are
    /// dropped from the stream, never from the file).
    #[arg(long, default_value_t = 64)]
    pub rerun_grpc_memory_mib: u64,
    /// Most gRPC servers at once; sessions beyond record to their files only.
    #[arg(long, default_value_t = 32)]
    pub rerun_grpc_max_servers: usize,
    /// A further origin (glob, e.g. `http://lab-pc:8080`) a web viewer may connect from; for
    /// a dashboard opened under a host name other than localhost/127.0.0.1. Repeatable.
    #[arg(long)]
    pub rerun_cors_origin: Vec<String>,
    /// Also push every session to the running viewer at this address
    /// (`rerun+http://HOST:9876/proxy` for a native `rerun` on its default port).
    #[arg(long)]
    pub rerun_connect: Option<ViewerUrl>,
}

impl RerunSinkArgs {
    /// The sinks, the gRPC servers bound on `host`.
    pub fn sinks(&self, host: IpAddr) -> RecordingSinks {
        let grpc = self.rerun_grpc.then(|| GrpcOptions {
            bind_ip: host,
            port_base: self.rerun_grpc_port_base,
            memory_limit_bytes: self.rerun_grpc_memory_mib.saturating_mul(1024 * 1024),
            max_servers: self.rerun_grpc_max_servers,
            cors_allowed_origins: self.rerun_cors_origin.clone(),
        });
        RecordingSinks::new(grpc, self.rerun_connect.clone())
    }
}
