//! The model-server client (`server:http://127.0.0.1:PORT`), for models that need their own
//! environment or machine: the handshake, the requests and their retries, over HTTP. The messages
//! themselves are `wire.rs`'s. NAME (with its version) from the handshake is the model's name in
//! the results ([`declared_name`]).

use std::time::Duration;

use super::answer::answer_flows;
use super::error::{Retried, ServerFault};
use super::wire::{query_buffer, scene_buffer, Extras, Prompt, ServerInfo, ServerReply, ServerRequest, WireArray};
use super::wire::{PROTOCOL, VERSIONS};
use super::{Flow, FlowError, FlowInput, FlowPredictor, InvalidFlow, LoadError, ModelFailure, ModelInfo, Wants};
use crate::spec::words::one_line;

/// The handshake gets its own short limit: a server that is up answers `info` at once.
const HANDSHAKE_TIMEOUT: Duration = Duration::from_secs(10);
/// How long a refused connection is retried at start-up.
const STARTUP_GRACE: Duration = Duration::from_secs(5);

/// The model's name in records, tables and the leaderboard: the name the server's handshake
/// declares, with `@VERSION` when it declares its `model_version`. Not the URL: its port changes
/// from run to run (`flowbench.evaluate` takes a free one), so the same model would have a new
/// name each time; the URL stays in `config.json` (`run.model`), the run's provenance. A name
/// that reads as one of flowbench's model strings (`oracle`, `python:…`) is refused, so a
/// served model can never pass for a built-in one, nor take its notes on the leaderboard.
pub fn declared_name(url: &str, model: &str, version: Option<&str>) -> Result<String, LoadError> {
    let refuse = |field: &'static str, value: &str, why: &'static str| LoadError::Name { url: url.into(), field, value: value.into(), why };
    for (field, value) in [("model", Some(model)), ("model_version", version)] {
        match value {
            Some(v) if v.trim().is_empty() => return Err(refuse(field, v, "which is blank")),
            Some(v) if v.chars().any(char::is_control) => return Err(refuse(field, v, "which holds a control character")),
            _ => {}
        }
    }
    let kind = model.split(':').next().unwrap_or_default().trim();
    if crate::spec::model::model_kind(kind).is_some() || model.starts_with('{') {
        return Err(refuse("model", model, "which reads as one of flowbench's own model strings (run.model)"));
    }
    Ok(match version {
        Some(v) => format!("{model}@{v}"),
        None => model.to_string(),
    })
}

pub struct ServerModel {
    url: String,
    agent: ureq::Agent,
    timeout: Duration,
    /// How long a request is retried while the server cannot be reached (`flow.server_retry_s`).
    retry: Duration,
    info: ModelInfo,
    /// The protocol version the server speaks (1 or 2).
    version: u32,
}

/// Whether a transport error is the request's time limit passing (ureq says so only in words).
fn timed_out(t: &ureq::Transport) -> bool {
    let text = t.to_string();
    text.contains("timed out") || text.contains("WouldBlock")
}

/// What went wrong with a request to the server at `url`, given `timeout` to answer.
fn fault(url: &str, e: ureq::Error, timeout: Duration) -> ServerFault {
    let url = url.to_string();
    match e {
        ureq::Error::Status(code, resp) => {
            let body = resp.into_string().unwrap_or_default();
            let msg = serde_json::from_str::<serde_json::Value>(&body)
                .ok()
                .and_then(|v| v.get("error").and_then(|m| m.as_str()).map(String::from))
                .unwrap_or(body);
            ServerFault::Answered { url, code, message: one_line(&msg).into_owned() }
        }
        ureq::Error::Transport(t) if timed_out(&t) => ServerFault::Timeout { url, after_s: timeout.as_secs_f64() },
        ureq::Error::Transport(t) => ServerFault::Unreachable { url, detail: t.to_string() },
    }
}

impl ServerModel {
    /// Connects and checks the protocol version (the handshake): `/v2/info`, and `/v1/info` when
    /// the server has no version-2 endpoint (404).
    pub fn connect(url: &str, timeout_s: f64, retry_s: f64) -> Result<Self, FlowError> {
        let timeout = Duration::from_secs_f64(timeout_s);
        let retry = Duration::from_secs_f64(retry_s);
        let probe = ureq::AgentBuilder::new().timeout(HANDSHAKE_TIMEOUT).build();
        let info = match ask_info(&probe, url, 2) {
            Err(e) if matches!(*e, ureq::Error::Status(404, _)) => ask_info(&probe, url, 1),
            r => r,
        };
        let info: ServerInfo = info
            .map_err(|e| LoadError::Unreachable(fault(url, *e, HANDSHAKE_TIMEOUT)))?
            .into_json()
            .map_err(|e| LoadError::UnreadableInfo { url: url.into(), error: e.to_string() })?;
        if info.protocol != PROTOCOL || !VERSIONS.contains(&info.version) {
            return Err(LoadError::Protocol { url: url.into(), protocol: info.protocol, version: info.version }.into());
        }
        let wants =
            Wants::from_names(info.wants.iter().map(String::as_str)).map_err(|error| LoadError::ServerWants { url: url.into(), error })?;
        let name = declared_name(url, &info.model, info.model_version.as_deref())?;
        let declared = ModelInfo { needs_rgb: info.needs_rgb, wants, ..ModelInfo::named(name) };
        let agent = ureq::AgentBuilder::new().timeout(timeout).build();
        Ok(Self { url: url.to_string(), agent, timeout, retry, info: declared, version: info.version })
    }

    /// The request for `input` in the server's version: version 1 carries none of the camera.
    fn request<'a>(&self, input: &FlowInput<'a>) -> ServerRequest<'a> {
        let v2 = self.version >= 2;
        let extras = Extras::of(if v2 { self.info.wants } else { Wants::default() }, input);
        let (w, h) = (extras.width, extras.height);
        ServerRequest {
            version: self.version,
            scene: WireArray::f32(vec![input.scene.len(), 6], &scene_buffer(input.scene)),
            query: WireArray::f64(vec![input.query.len(), 3], &query_buffer(input.query)),
            prompt: Prompt::of(input, self.version),
            depth: extras.depth.map(|d| WireArray::f32(vec![h, w], &d)),
            rgb: extras.rgb.map(|c| WireArray::u8(vec![h, w, 3], &c)),
            query_pixels: extras.query_pixels.map(|p| WireArray::f64(vec![input.query.len(), 2], &p)),
        }
    }
}

/// The first and the longest pause between two tries of a request to a server that cannot be
/// reached.
const RETRY_PAUSES: (Duration, Duration) = (Duration::from_millis(100), Duration::from_secs(1));

/// Whether a failed request may succeed if sent again: the server could not be reached or went
/// away mid-answer (refused, reset, closed), not one that answered or took too long to.
fn unreachable(e: &ureq::Error) -> bool {
    match e {
        ureq::Error::Status(..) => false,
        ureq::Error::Transport(t) => {
            !timed_out(t)
                && matches!(
                    t.kind(),
                    ureq::ErrorKind::ConnectionFailed | ureq::ErrorKind::Io | ureq::ErrorKind::BadStatus | ureq::ErrorKind::Dns
                )
        }
    }
}

impl ServerModel {
    /// `POST /v{version}/predict` with `body`, sent again, with growing pauses, while the server
    /// cannot be reached and `flow.server_retry_s` has not passed since the first try. A request
    /// is the same every time (its seed included), so a retried prediction is the one the first
    /// try would have given.
    fn post_retried(&self, body: &[u8]) -> Result<ureq::Response, FlowError> {
        let url = format!("{}/v{}/predict", self.url, self.version);
        let started = std::time::Instant::now();
        let (mut pause, longest) = RETRY_PAUSES;
        let mut tries = 1;
        loop {
            match self.agent.post(&url).set("Content-Type", "application/json").send_bytes(body) {
                Ok(r) => return Ok(r),
                Err(e) if unreachable(&e) && started.elapsed() + pause <= self.retry => {
                    std::thread::sleep(pause);
                    pause = (pause * 2).min(longest);
                    tries += 1;
                }
                Err(e) => {
                    let retried =
                        (tries > 1).then(|| Retried { tries, over_s: started.elapsed().as_secs_f64(), retry_s: self.retry.as_secs_f64() });
                    return Err(ModelFailure::Server { fault: fault(&self.url, e, self.timeout), retried }.into());
                }
            }
        }
    }
}

/// `GET /v{version}/info`, a refused connection retried for a few seconds: a server started just
/// before the run (`serve.py … &`) may not listen yet.
fn ask_info(probe: &ureq::Agent, url: &str, version: u32) -> Result<ureq::Response, Box<ureq::Error>> {
    let started = std::time::Instant::now();
    loop {
        match probe.get(&format!("{url}/v{version}/info")).call() {
            Err(ureq::Error::Transport(t)) if t.kind() == ureq::ErrorKind::ConnectionFailed && started.elapsed() < STARTUP_GRACE => {
                std::thread::sleep(Duration::from_millis(100));
            }
            r => return r.map_err(Box::new),
        }
    }
}

impl FlowPredictor for ServerModel {
    fn info(&self) -> ModelInfo {
        self.info.clone()
    }

    fn predict(&mut self, input: &FlowInput<'_>) -> Result<Vec<Flow>, FlowError> {
        let body = serde_json::to_vec(&self.request(input)).expect("a request serialises");
        reply_flows(self.post_retried(&body)?.into_reader(), &self.url, input)
    }
}

/// The flows of a predict reply's body (`{"flow": ARRAY}`), as the server at `url` sent it.
pub(super) fn reply_flows(body: impl std::io::Read, url: &str, input: &FlowInput<'_>) -> Result<Vec<Flow>, FlowError> {
    let reply: ServerReply =
        serde_json::from_reader(body).map_err(|e| ModelFailure::UnreadableReply { url: url.into(), error: e.to_string() })?;
    let data = reply.flow.to_f64().map_err(InvalidFlow::Array)?;
    answer_flows(&reply.flow.shape, &data, input)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::flow::StepCamera;

    /// A version-1 server, as an older `serve.py`: 404 at /v2/info; at /v1/predict it answers a
    /// still flow for two points, and records each request's body.
    fn old_server() -> (String, std::sync::mpsc::Receiver<serde_json::Value>) {
        use std::io::{BufRead, BufReader, Read, Write};
        let listener = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
        let url = format!("http://{}", listener.local_addr().unwrap());
        let (tx, rx) = std::sync::mpsc::channel();
        std::thread::spawn(move || {
            for stream in listener.incoming() {
                let mut stream = stream.unwrap();
                let mut reader = BufReader::new(stream.try_clone().unwrap());
                let (mut line, mut length) = (String::new(), 0);
                reader.read_line(&mut line).unwrap();
                let path = line.split_whitespace().nth(1).unwrap_or_default().to_string();
                loop {
                    let mut h = String::new();
                    reader.read_line(&mut h).unwrap();
                    if let Some(n) = h.to_ascii_lowercase().strip_prefix("content-length:") {
                        length = n.trim().parse().unwrap();
                    }
                    if h == "\r\n" {
                        break;
                    }
                }
                let mut body = vec![0; length];
                reader.read_exact(&mut body).unwrap();
                let (code, reply) = match path.as_str() {
                    "/v1/info" => (200, serde_json::json!({"protocol": PROTOCOL, "version": 1, "model": "old", "needs_rgb": false})),
                    "/v1/predict" => {
                        let _ = tx.send(serde_json::from_slice(&body).unwrap());
                        (
                            200,
                            serde_json::json!({"flow": WireArray::f64(vec![2, 2, 3], &[0.0, 0.0, 0.8, 0.0, 0.0, 0.8, 0.01, 0.0, 0.8, 0.01, 0.0, 0.8])}),
                        )
                    }
                    _ => (404, serde_json::json!({"error": "no endpoint"})),
                };
                let text = reply.to_string();
                let head = format!(
                    "HTTP/1.1 {code} X\r\nContent-Type: application/json\r\nContent-Length: {}\r\nConnection: close\r\n\r\n",
                    text.len()
                );
                let _ = stream.write_all((head + &text).as_bytes());
            }
        });
        (url, rx)
    }

    #[test]
    fn a_version_1_server_is_spoken_to_in_version_1() {
        let (url, requests) = old_server();
        let mut m = ServerModel::connect(&url, 5.0, 0.0).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!((m.version, m.info.wants), (1, Wants::default()));
        // Even a client that wanted everything sends a version-1 server none of the camera.
        m.info.wants = Wants { camera: true, rgbd: true, pixels: true };
        let scene = crate::observe::Cloud { points: vec![nalgebra::Point3::new(0.0, 0.0, 0.8)], colors: vec![[0.5; 3]], labels: vec![0] };
        let query = [nalgebra::Point3::new(0.0, 0.0, 0.8), nalgebra::Point3::new(0.01, 0.0, 0.8)];
        let k = crate::observe::Intrinsics::from_fovy(64, 48, 45.0);
        let camera = StepCamera { intrinsics: k, pose: nalgebra::Isometry3::identity(), depth: Some(&[]), rgb: None };
        let input =
            FlowInput { scene: &scene, query: &query, instruction: "x", horizon: 1, seed: 3, privileged: None, camera: Some(&camera) };
        let f = m.predict(&input).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(f[0].tracks[1][1], query[1]);
        let body = requests.recv().unwrap();
        assert_eq!(body["version"], 1);
        for key in ["camera", "depth", "rgb", "query_pixels"] {
            assert!(body.get(key).is_none(), "a version-1 request has no {key}: {body}");
        }
    }

    #[test]
    fn a_served_model_is_named_by_its_handshake_not_its_url() {
        let (url, _) = old_server();
        let m = ServerModel::connect(&url, 5.0, 0.0).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(m.info().name, "old", "the handshake's name, without the port");
        assert_eq!(declared_name(&url, "StraightLine", Some("1.2")).unwrap(), "StraightLine@1.2");
        for (name, version, why) in [
            ("", None, "which is blank"),
            ("Mine", Some(" "), "which is blank"),
            ("Mine\nsecond line", None, "control character"),
            ("oracle", None, "flowbench's own model strings"),
            ("python:m.py:M", None, "flowbench's own model strings"),
            ("{\"class\":\"M\"}", None, "flowbench's own model strings"),
        ] {
            let e = declared_name("http://127.0.0.1:1", name, version).unwrap_err().to_string();
            assert!(e.contains(why) && e.contains("http://127.0.0.1:1") && e.contains("evaluate(name="), "{name:?}: {e}");
            assert_eq!(e.lines().count(), 1, "{e}");
        }
    }

    #[test]
    fn a_server_that_is_not_there_is_a_clear_error() {
        // Port 9 (discard) on loopback: nothing listens there on these machines.
        let e = ServerModel::connect("http://127.0.0.1:9", 1.0, 0.0).err().expect("no server");
        assert!(e.to_string().contains("cannot reach the model server"), "{e}");
    }
}
