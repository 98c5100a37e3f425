//! Frame capture during an episode: `Film` holds the frames and the overlay of the policy step
//! in progress and, while filming, splits the episode's physics calls at a fixed sim-time rate to
//! render a viewer frame at each boundary (the episode's recorder, `episode::rollout_video`, calls
//! it). Rendering reads the state only and the steps run are the same, so a filmed episode is the
//! episode `run` records.

use std::time::Instant;

use nalgebra::Point3;

use super::camera::ViewerCamera;
use super::draw::{draw_overlay, Canvas, Overlay};
use super::gif::{dither, encode, GifError};
use crate::sim::{Engine, LookAtCamera, Render, SimError};
use crate::video::config::VideoConfig;

pub struct Film {
    view: LookAtCamera,
    camera: ViewerCamera,
    fps: f64,
    draw: bool,
    filming: bool,
    /// Physics steps until the next frame (0: at the next physics call).
    until_frame: usize,
    overlay: Option<Overlay>,
    frames: Vec<Canvas>,
    /// The first rendering error; filming stops there and the episode goes on.
    error: Option<SimError>,
    busy_s: f64,
}

impl Film {
    pub fn new(cfg: &VideoConfig) -> Self {
        let c = &cfg.camera;
        let view = LookAtCamera {
            position: Point3::from(c.position_m),
            look_at: Point3::from(c.look_at_m),
            fovy_deg: c.fovy_deg,
            width: cfg.width,
            height: cfg.height,
        };
        Self {
            view,
            camera: ViewerCamera::new(&view),
            fps: cfg.fps,
            draw: cfg.overlay,
            filming: false,
            until_frame: 0,
            overlay: None,
            frames: Vec::new(),
            error: None,
            busy_s: 0.0,
        }
    }

    /// Starts filming: a frame at the next physics call, then one every 1/fps of sim time.
    pub fn start(&mut self) {
        self.filming = self.error.is_none();
        self.until_frame = 0;
    }

    /// What the frames from now on show: the current policy step's flow and plan, or nothing.
    pub fn show(&mut self, overlay: Option<Overlay>) {
        self.overlay = overlay;
    }

    /// Renders one frame now, with the overlay drawn in.
    pub fn capture(&mut self, engine: &mut dyn Render) {
        if !self.filming {
            return;
        }
        let started = Instant::now();
        match engine.render_view(&self.view) {
            Ok(rgb) => {
                let mut canvas = Canvas::new(self.view.width, self.view.height, rgb);
                dither(&mut canvas);
                if let (true, Some(o)) = (self.draw, &self.overlay) {
                    draw_overlay(&mut canvas, &self.camera, o);
                }
                self.frames.push(canvas);
            }
            Err(e) => {
                self.error = Some(e);
                self.filming = false;
            }
        }
        self.busy_s += started.elapsed().as_secs_f64();
    }

    /// Before `steps` physics steps: captures a frame if one is due, and returns how many of
    /// the steps may run before the next.
    pub fn next_chunk(&mut self, engine: &mut dyn Engine, steps: usize) -> usize {
        if !self.filming {
            return steps;
        }
        if self.until_frame == 0 {
            self.capture(engine);
            self.until_frame = (1.0 / (self.fps * engine.physics_dt())).round().max(1.0) as usize;
        }
        let n = steps.min(self.until_frame);
        self.until_frame -= n;
        n
    }

    pub fn frames(&self) -> &[Canvas] {
        &self.frames
    }

    /// Wall time spent rendering and drawing frames, seconds (timings only).
    pub fn busy_s(&self) -> f64 {
        self.busy_s
    }

    /// The video as a GIF, or why there is none (a rendering error comes first).
    pub fn gif(&self) -> Result<Vec<u8>, FilmError> {
        if let Some(e) = &self.error {
            return Err(FilmError::Render(e.to_string()));
        }
        Ok(encode(&self.frames, self.fps)?)
    }
}

#[derive(Debug, thiserror::Error)]
pub enum FilmError {
    #[error("rendering a video frame: {0}")]
    Render(String),
    #[error(transparent)]
    Gif(#[from] GifError),
}
