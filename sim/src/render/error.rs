//! Errors of the renderer: a bad scene description, a bad camera for rendering, or a backdrop
//! image that cannot be read.

use std::path::PathBuf;

/// What can go wrong when building a [`super::Renderer`]. Rendering a frame itself cannot fail.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    /// A field of the `[scene]` table is out of range; `field` is its full path, e.g.
    /// `scene.target.radius_m`.
    #[error("{field} {message}")]
    InvalidScene {
        /// Dotted path of the offending field.
        field: String,
        /// What is wrong with it, including the value found.
        message: String,
    },
    /// The camera cannot be rendered with this renderer.
    #[error("camera: {0}")]
    UnsupportedCamera(String),
    /// The backdrop image could not be read or decoded.
    #[error("scene.background.path: cannot load backdrop image {path}")]
    BackdropImage {
        /// The path as resolved.
        path: PathBuf,
        /// The underlying failure.
        #[source]
        source: image::ImageError,
    },
}

impl RenderError {
    /// Error for the field at `field`: `message` should read after the field name.
    pub(crate) fn field(field: impl Into<String>, message: impl Into<String>) -> Self {
        Self::InvalidScene {
            field: field.into(),
            message: message.into(),
        }
    }
}
