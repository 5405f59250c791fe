//! Settings of a regularisation run.

/// Which method moves the nodes.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Strategy {
    /// The paper's gradient method (eq. 4–6): only nodes of invalid elements (and, stalled, their neighbours') move.
    Paper,
    /// Foldover-free energy (Garanzha et al. 2021) minimised by L-BFGS, then quality raised.
    #[default]
    Untangle,
}

impl Strategy {
    /// Short lowercase name ("paper", "untangle").
    pub const fn name(self) -> &'static str {
        match self {
            Strategy::Paper => "paper",
            Strategy::Untangle => "untangle",
        }
    }

    /// The strategy with this short name.
    pub fn from_name(name: &str) -> Option<Strategy> {
        match name {
            "paper" => Some(Strategy::Paper),
            "untangle" => Some(Strategy::Untangle),
            _ => None,
        }
    }
}

impl std::fmt::Display for Strategy {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// Which nodes count as surface nodes (held within the surface radius).
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub enum SurfaceNodes {
    /// Every node on the mesh boundary.
    #[default]
    Boundary,
    /// The nodes of the named node set of the mesh.
    Set(String),
    /// These node indices (0-based).
    Nodes(Vec<usize>),
}

/// Settings of [`crate::regularize`].
#[derive(Clone, Debug, PartialEq)]
pub struct Params {
    /// The method.
    pub strategy: Strategy,
    /// Which nodes are surface nodes.
    pub surface: SurfaceNodes,
    /// Largest move of a surface node from its input position, in mesh units;
    /// `None` means a quarter of the mean edge length. Zero pins them.
    pub surface_radius: Option<f64>,
    /// Target min scaled Jacobian of the quality phase (`untangle` only).
    pub min_quality: f64,
    /// Rings of neighbours around bad elements that may move (`untangle`).
    pub rings: usize,
    /// Iteration cap: paper steps, or ε rounds per solve for `untangle`.
    pub max_iterations: usize,
}

impl Default for Params {
    fn default() -> Self {
        Params {
            strategy: Strategy::Untangle,
            surface: SurfaceNodes::Boundary,
            surface_radius: None,
            min_quality: 0.2,
            rings: 1,
            max_iterations: 500,
        }
    }
}
