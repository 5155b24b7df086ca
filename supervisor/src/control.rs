//! The supervisor's control channel (iceoryx2 request-response): `supervisor status`
//! and `supervisor restart STAGE` from another terminal, against the running match.

use std::time::{Duration, Instant};

use anyhow::{Result, anyhow, bail};
use iceoryx2::prelude::*;
use iceoryx2::service::port_factory::request_response::PortFactory;
use ipc_types::{ControlOutcome, ControlRequest, ControlResponse, StageId, StageState};
use runtime::Prefix;
use runtime::ipc::service_name;
use serde_json::json;

/// Node name of the supervisor; exactly one live node of this name per prefix.
pub const NODE_NAME: &str = "supervisor";

/// How long a client waits for the supervisor's answer.
const ANSWER_TIMEOUT: Duration = Duration::from_secs(3);

type ControlService = PortFactory<ipc::Service, ControlRequest, (), ControlResponse, ()>;

/// The control service, opened or created; it admits one server: one supervisor.
pub fn service(node: &Node<ipc::Service>) -> Result<ControlService> {
    node.service_builder(&service_name("control")?)
        .request_response::<ControlRequest, ControlResponse>()
        .max_servers(1)
        .max_clients(8)
        .open_or_create()
        .map_err(|e| anyhow!("opening the control service: {e:?}"))
}

/// Sends `request` to the supervisor running on `prefix` and returns its answer.
pub fn ask(prefix: &Prefix, request: ControlRequest) -> Result<ControlResponse> {
    let running = prefix
        .live_nodes()?
        .iter()
        .any(|(name, _)| name == NODE_NAME);
    if !running {
        bail!("no supervisor is running on prefix {prefix}");
    }
    let node = prefix.node("supervisor-client")?;
    let client = service(&node)?
        .client_builder()
        .create()
        .map_err(|e| anyhow!("connecting to the supervisor: {e:?}"))?;
    let pending = client
        .send_copy(request)
        .map_err(|e| anyhow!("sending to the supervisor: {e:?}"))?;
    let deadline = Instant::now() + ANSWER_TIMEOUT;
    while Instant::now() < deadline {
        if let Some(response) = pending
            .receive()
            .map_err(|e| anyhow!("receiving from the supervisor: {e:?}"))?
        {
            let response = *response.payload();
            return match ControlOutcome::from_repr(response.outcome) {
                Some(ControlOutcome::Ok) => Ok(response),
                Some(ControlOutcome::UnknownStage) => bail!("the supervisor knows no such stage"),
                Some(ControlOutcome::Failed) => {
                    bail!("the supervisor could not carry the request out (see its log)")
                }
                _ => bail!("the supervisor refused the request"),
            };
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    bail!(
        "the supervisor on prefix {prefix} did not answer within {} s",
        ANSWER_TIMEOUT.as_secs()
    )
}

/// A status answer as JSON, for scripts (`supervisor status --json`).
pub fn to_json(response: &ControlResponse) -> serde_json::Value {
    let stages: serde_json::Map<String, serde_json::Value> = response
        .stages
        .iter()
        .take(response.stage_count as usize)
        .filter_map(|status| {
            let stage = StageId::from_repr(status.stage)?;
            let state = StageState::from_repr(status.state).unwrap_or_default();
            Some((
                stage.name().to_owned(),
                json!({
                    "state": state.to_string(),
                    "pid": status.pid,
                    "standby_pid": status.standby_pid,
                    "restarts": status.restarts,
                    "rate_hz": status.rate_hz,
                    "processing_p50_ns": status.processing_p50_ns,
                    "processing_p99_ns": status.processing_p99_ns,
                    "age_p99_ns": status.age_p99_ns,
                    "frames_in": status.frames_in,
                    "frames_out": status.frames_out,
                    "skipped": status.skipped,
                }),
            ))
        })
        .collect();
    json!({
        "supervisor_pid": response.supervisor_pid,
        "operator_stop": response.operator_stop != 0,
        "uptime_s": response.uptime_ns as f64 / 1e9,
        "frames": response.frames,
        "deadline_misses": response.deadline_misses,
        "end_to_end_p50_ns": response.end_to_end_p50_ns,
        "end_to_end_p99_ns": response.end_to_end_p99_ns,
        "stages": stages,
        "team_link": team_link_json(&response.team_link),
    })
}

/// The team client's connection as JSON.
fn team_link_json(link: &ipc_types::TeamLinkFrame) -> serde_json::Value {
    let state = link.state().unwrap_or_default();
    let verification =
        ipc_types::TeamVerification::from_repr(link.verification).unwrap_or_default();
    let advantage = ipc_types::AdvantageChoice::from_repr(link.advantage).unwrap_or_default();
    json!({
        "state": state.to_string(),
        "controller": link.controller(),
        "verification": verification.to_string(),
        "advantage": advantage.to_string(),
        "desired_keeper": (link.desired_keeper != ipc_types::NO_KEEPER).then_some(link.desired_keeper),
        "registrations": link.registrations,
        "disconnects": link.disconnects,
        "replies": link.replies,
        "rejections": link.rejections,
        "last_error": link.last_error(),
    })
}
