//! Errors of the renderer: a bad scene description, a bad camera for rendering, or a backdrop
//! image that cannot be read.

use std::path::PathBuf;

/// What can go wrong when building a [`super::Renderer`]. Rendering a frame itself cannot fail.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    /// The `[scene]` table or the camera cannot be rendered.
    #[error(transparent)]
    Scene(#[from] crate::scenario::SceneError),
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
