//! What a model declares of itself: the name results are reported under and the inputs it reads.
//! A plugin declares it once, when it loads (a Python plugin's attributes, a sealed child's or a
//! model server's handshake); a built-in model knows it. The harness reads it at every step to
//! decide what to render and send, so one type serves every kind of model.

/// What a model may ask for beyond the cloud and the query points (docs/models.md, "Inputs"):
/// each is sent only to a model that declares it, so a model written before these existed is
/// called as it always was.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Wants {
    /// The intrinsics, the camera's pose in the robot base frame and the gravity direction.
    pub camera: bool,
    /// The step's depth image (and the colour image, when the model reads RGB).
    pub rgbd: bool,
    /// The query points' pixels.
    pub pixels: bool,
}

/// A declared input that is not one of [`Wants::NAMES`].
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("the model wants `{input}`, which is not an input; the inputs are {}", Wants::NAMES.join(", "))]
pub struct UnknownInput {
    pub input: String,
}

impl Wants {
    /// The names a model declares them by, in order: `camera`, `rgbd`, `pixels`.
    pub const NAMES: [&'static str; 3] = ["camera", "rgbd", "pixels"];

    /// From declared names; a name that is not one of [`Wants::NAMES`] is refused.
    pub fn from_names<'n>(names: impl IntoIterator<Item = &'n str>) -> Result<Self, UnknownInput> {
        let mut w = Wants::default();
        for n in names {
            match n {
                "camera" => w.camera = true,
                "rgbd" => w.rgbd = true,
                "pixels" => w.pixels = true,
                other => return Err(UnknownInput { input: other.to_string() }),
            }
        }
        Ok(w)
    }
}

#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ModelInfo {
    /// The name results are reported under (`oracle`, `null`, a plugin's model string, a served
    /// model's declared name).
    pub name: String,
    /// Whether the model reads RGB; the harness skips rendering colour when no model needs it.
    pub needs_rgb: bool,
    /// Whether the model is a built-in reference that reads simulator truth.
    pub needs_privileged: bool,
    /// The inputs beyond the cloud the model declared.
    pub wants: Wants,
}

impl ModelInfo {
    /// A model that declares nothing but its name: it reads RGB (the safe default, as a plugin
    /// that does not say otherwise), no simulator truth, and no input beyond the cloud.
    pub fn named(name: impl Into<String>) -> Self {
        Self { name: name.into(), needs_rgb: true, needs_privileged: false, wants: Wants::default() }
    }

    /// What a plugin declared: its `needs_rgb` and the names of the inputs it `wants`.
    pub fn declared(name: String, needs_rgb: bool, wants: &[String]) -> Result<Self, UnknownInput> {
        Ok(Self { needs_rgb, wants: Wants::from_names(wants.iter().map(String::as_str))?, ..Self::named(name) })
    }
}
