//! Which graphics adapter renders: the user's choice (`auto`, `software`, a name), the ranking
//! that prefers a real GPU, and how an adapter is described in logs and errors. Knows nothing of
//! pipelines or frames.

use super::RenderError;

/// Which adapter renders.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub enum AdapterChoice {
    /// A real GPU when there is one, else a software rasteriser.
    #[default]
    Auto,
    /// A software rasteriser only (lavapipe or llvmpipe): what golden images are made with.
    Software,
    /// The first adapter whose description (`name (backend, type)`) contains this, any case.
    Named(String),
}

/// The adapter a renderer uses, as logged.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct AdapterSummary {
    /// The adapter's name as its driver reports it (a GPU's model, "llvmpipe ...").
    pub name: String,
    /// The graphics API it runs on ("Vulkan", "Gl", ...).
    pub backend: String,
    /// Its kind ("DiscreteGpu", "IntegratedGpu", "Cpu", ...).
    pub device_type: String,
    /// The driver's own description; may be empty.
    pub driver: String,
}

impl std::fmt::Display for AdapterSummary {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{} ({}, {})", self.name, self.backend, self.device_type)?;
        if !self.driver.is_empty() {
            write!(f, " driver {}", self.driver)?;
        }
        Ok(())
    }
}

pub(super) fn summary(info: &wgpu::AdapterInfo) -> AdapterSummary {
    AdapterSummary {
        name: info.name.clone(),
        backend: format!("{:?}", info.backend),
        device_type: format!("{:?}", info.device_type),
        driver: info.driver_info.clone(),
    }
}

/// Rank for `Auto`: real GPUs first, then software; Vulkan before GL on ties.
fn rank(info: &wgpu::AdapterInfo) -> (u8, u8) {
    let kind = match info.device_type {
        wgpu::DeviceType::DiscreteGpu => 0,
        wgpu::DeviceType::IntegratedGpu => 1,
        wgpu::DeviceType::VirtualGpu => 2,
        wgpu::DeviceType::Cpu => 3,
        wgpu::DeviceType::Other => 4,
    };
    let backend = match info.backend {
        wgpu::Backend::Vulkan => 0,
        wgpu::Backend::Gl => 1,
        _ => 2,
    };
    (kind, backend)
}

/// Whether `adapter` is one `choice` accepts.
pub fn matches(choice: &AdapterChoice, adapter: &wgpu::Adapter) -> bool {
    let info = adapter.get_info();
    match choice {
        AdapterChoice::Auto => true,
        AdapterChoice::Software => info.device_type == wgpu::DeviceType::Cpu,
        AdapterChoice::Named(n) => summary(&info)
            .to_string()
            .to_lowercase()
            .contains(&n.to_lowercase()),
    }
}

/// Sorts adapters as `Auto` prefers them: real GPUs first, Vulkan before GL.
pub fn sort_adapters(adapters: &mut [wgpu::Adapter]) {
    adapters.sort_by_key(|a| rank(&a.get_info()));
}

/// The error for no adapter matching `choice` among `found`.
pub fn no_adapter(choice: &AdapterChoice, found: &[AdapterSummary]) -> RenderError {
    RenderError::NoAdapter {
        wanted: match choice {
            AdapterChoice::Auto => "any adapter".into(),
            AdapterChoice::Software => "a software adapter (lavapipe or llvmpipe)".into(),
            AdapterChoice::Named(n) => format!("an adapter matching `{n}`"),
        },
        found: found.iter().map(ToString::to_string).collect(),
    }
}

/// How an adapter is logged.
pub fn describe(adapter: &wgpu::Adapter) -> AdapterSummary {
    summary(&adapter.get_info())
}
