//! Manipulator dynamics `M(q) qdd + C(q, qd) qd + G(q) = tau` over an immutable [`Model`] and a
//! reusable [`Data`] workspace (the Pinocchio shape).
//!
//! A [`Model`] describes a robot: the paper's planar two-link arm in closed form
//! ([`Model::two_link`]) or a serial chain loaded from URDF ([`Model::from_urdf_file`],
//! [`Model::from_urdf_str`], [`Model::builtin`]). [`Model::new_data`] allocates every buffer
//! once; the `compute_*` methods, [`Model::forward_dynamics`] and the free functions [`rnea`],
//! [`aba`] and [`crba_forward_dynamics`] then write into named [`Data`] fields and never
//! allocate, so they can run inside a real-time loop.
//!
//! Matrices are row-major `n x n` slices (`data.mass[i * n + j] = M_ij`), vectors are `n`-slices,
//! where `n = model.dof()`. Passing slices of another length is a programming error and panics;
//! callers size their buffers from `dof()` once, at construction.
//!
//! For chains, the algorithms are the standard recursive ones, one per file under `src/chain/`
//! with its recursion in the file's docs: RNEA (inverse dynamics, `C qd + G`, `G`), CRBA (`M`),
//! ABA (forward dynamics), and the Christoffel-consistent Coriolis matrix of Echeandia &
//! Wensing (2021), the same matrix as Pinocchio's `computeCoriolisMatrix`. Committed Pinocchio
//! fixtures (`tests/fixtures/`) pin every output to 1e-9.
//!
//! ```
//! use ppc_dynamics::{Model, TwoLinkParams};
//!
//! let model = Model::two_link(TwoLinkParams::PAPER).unwrap();
//! let mut data = model.new_data();
//! model.compute_mass_matrix(&mut data, &[0.0, 0.0]);
//! assert!((data.mass[0] - 1.157).abs() < 1e-12);            // M11 at q2 = 0
//! model.compute_gravity(&mut data, &[0.0, 0.0]);
//! assert!((data.gravity[0] - 4.0221).abs() < 1e-12);         // G1 at q = 0, N m
//! let qdd = model.forward_dynamics(&mut data, &[0.0, 0.0], &[0.0, 0.0], &[4.0221, 0.4905]);
//! assert!(qdd.iter().all(|a| a.abs() < 1e-12));             // gravity exactly compensated
//!
//! // The same arm from its URDF file equals the closed form.
//! let urdf = Model::builtin("two_link_urdf").unwrap();
//! let mut d2 = urdf.new_data();
//! urdf.compute_gravity(&mut d2, &[0.0, 0.0]);
//! assert!((d2.gravity[0] - 4.0221).abs() < 1e-12);
//!
//! // Inverse dynamics inverts forward dynamics.
//! let tau = ppc_dynamics::rnea(&urdf, &mut d2, &[0.3, -0.2], &[1.0, 2.0], &[0.5, -0.5]).to_vec();
//! let qdd = urdf.forward_dynamics(&mut d2, &[0.3, -0.2], &[1.0, 2.0], &tau);
//! assert!((qdd[0] - 0.5).abs() < 1e-12 && (qdd[1] + 0.5).abs() < 1e-12);
//! ```

mod chain;
pub mod linalg;
mod two_link;

pub use two_link::{InertiaConvention, TwoLinkParams};

use chain::{Chain, ChainData};
use nalgebra::Vector3;
use std::collections::BTreeMap;

/// The largest URDF accepted, bytes (32 MiB): [`Model::from_urdf_file`] refuses a larger file
/// before reading it (and reads at most this much plus one byte, so a file growing meanwhile
/// is still refused); [`Model::from_urdf_str`] refuses a longer text.
pub const MAX_URDF_BYTES: u64 = 32 * 1024 * 1024;

/// The most `<link>` elements a URDF may have, counted before the tree is built.
pub const MAX_URDF_LINKS: usize = 1000;

/// The most `<joint>` elements a URDF may have, counted before the tree is built.
pub const MAX_URDF_JOINTS: usize = 1000;

/// The most degrees of freedom a chain may have (the workspace holds `n x n` matrices).
pub const MAX_DOF: usize = 64;

/// Relative tolerance of the link-inertia checks: each principal moment must be
/// `>= -INERTIA_REL_TOL * trace` (0 is allowed: positive semi-definite) and the largest must not
/// exceed the sum of the other two by more than `INERTIA_REL_TOL * trace` (rounding in the
/// printed tensor).
pub const INERTIA_REL_TOL: f64 = 1e-6;

/// [`Model::is_mass_matrix_positive_definite`] requires every pivot of the Cholesky
/// factorisation of `M(q)` to exceed this times the largest diagonal entry of `M(q)`.
pub const MASS_MATRIX_PD_REL_TOL: f64 = 1e-12;

/// How to cut a serial chain out of a URDF tree ([`Model::from_urdf_file_with`],
/// [`Model::from_urdf_str_with`]); the default is no tip and no locked joint.
///
/// The model is the chain of joints from the root link to [`tip`](Self::tip). A revolute,
/// continuous or prismatic joint is a degree of freedom iff it is on that chain, is not in
/// [`locked`](Self::locked) and has no `<mimic>`; every other one is locked (made fixed, the
/// links it carries merged into the chain body they hang from, mass included) at
///
/// ```text
/// q_j = locked[j]                          if named in `locked` (must be within its limits)
/// q_j = multiplier * q_master + offset     if it has <mimic> (q_master: the master's locked value)
/// q_j = clamp(0, lower_j, upper_j)         otherwise
/// ```
///
/// Without a tip the chain ends at the child link of the last joint that moves, if the joints
/// that move (joints in `locked`, and mimic joints of locked joints, do not count) lie on one
/// path from the root (links beyond it and on other branches are merged as above); a tree that branches into
/// several such chains is an error listing the candidate tips ([`ModelError::AmbiguousTip`]),
/// a tree whose other branches hang on fixed joints loads as one chain. A mimic joint whose
/// master is a degree of freedom is refused ([`ModelError::MimicJoint`]): coupled degrees of
/// freedom are not supported, lock the master or choose a tip before it. This is the reduced
/// model of Pinocchio's `buildReducedModel` with the same joints locked at the same values.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct UrdfOptions {
    /// The link the chain ends at (a URDF link name); `None`: the unique leaf (see above).
    pub tip: Option<String>,
    /// Joints held at a value (rad or m), by URDF joint name: off-chain joints at another value
    /// than the default, on-chain joints to remove them from the model.
    pub locked: BTreeMap<String, f64>,
}

impl UrdfOptions {
    /// These options with the chain's tip link `tip`.
    pub fn with_tip(mut self, tip: &str) -> UrdfOptions {
        self.tip = Some(tip.to_string());
        self
    }

    /// These options with joint `joint` locked at `value` (rad or m).
    pub fn with_locked(mut self, joint: &str, value: f64) -> UrdfOptions {
        self.locked.insert(joint.to_string(), value);
        self
    }
}

/// Why a model cannot be built. Every message names what is wrong (file, link or joint), why,
/// and what to do instead.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ModelError {
    /// A physical parameter is out of its range (e.g. a zero or negative mass).
    #[error("parameter `{name}` = {value}: {why}")]
    BadParameter {
        /// The parameter's name.
        name: &'static str,
        /// The offending value.
        value: f64,
        /// What the value must satisfy.
        why: &'static str,
    },
    /// A URDF file could not be read.
    #[error("cannot read URDF file `{path}`: {message}; check the path and its permissions")]
    Io {
        /// The path as given.
        path: String,
        /// The operating system's reason.
        message: String,
    },
    /// The text is not well-formed URDF XML.
    #[error(
        "`{source_name}` is not valid URDF: {message}; fix the XML (closed tags, quoted attributes, numeric values)"
    )]
    Xml {
        /// The file name (or the name given to [`Model::from_urdf_str`]).
        source_name: String,
        /// The parser's message.
        message: String,
    },
    /// The links and joints do not form a tree with one root.
    #[error("`{source_name}`: {message}")]
    Topology {
        /// The file name.
        source_name: String,
        /// What is wrong and how to fix it.
        message: String,
    },
    /// A joint names a link that is not defined.
    #[error(
        "`{source_name}`: joint `{joint}` refers to link `{link}`, which is not defined; add a <link name=\"{link}\"> or fix the joint's parent/child"
    )]
    UnknownLink {
        /// The file name.
        source_name: String,
        /// The joint.
        joint: String,
        /// The missing link.
        link: String,
    },
    /// Without a tip, the joints that move branch into several chains.
    #[error(
        "`{source_name}`: the moving joints branch at link `{branch}` into {count} chains, ending at links {candidates}; name the chain's tip (robot.tip = \"...\"): one of those links, or `{branch}` to lock every branch (joints off the chain are locked at their robot.lock value, else at 0, or at the limit nearest to 0)"
    )]
    AmbiguousTip {
        /// The file name.
        source_name: String,
        /// The deepest link common to every branch.
        branch: String,
        /// How many chains there are.
        count: usize,
        /// The candidate tip links, quoted and comma-separated, in file order.
        candidates: String,
    },
    /// A joint type other than revolute, continuous, prismatic or fixed.
    #[error(
        "`{source_name}`: joint `{joint}` is of type `{kind}`, which is not supported (yet); use revolute, continuous, prismatic or fixed joints (a fixed base, no floating or planar joints)"
    )]
    UnsupportedJoint {
        /// The file name.
        source_name: String,
        /// The joint.
        joint: String,
        /// Its URDF type.
        kind: String,
    },
    /// A `<mimic>` that cannot be honoured: an unknown or fixed master, a cycle, or a master
    /// that is a degree of freedom (coupled degrees of freedom are not supported).
    #[error("`{source_name}`: joint `{joint}` mimics joint `{leader}`: {why}")]
    MimicJoint {
        /// The file name.
        source_name: String,
        /// The mimicking joint.
        joint: String,
        /// The joint it follows.
        leader: String,
        /// What is wrong and how to fix it.
        why: String,
    },
    /// [`UrdfOptions::tip`] names no link of the robot.
    #[error(
        "`{source_name}`: the tip `{tip}` is not a link of this robot; valid links (closest first): {valid}"
    )]
    UnknownTip {
        /// The file name.
        source_name: String,
        /// The tip asked for.
        tip: String,
        /// The link names, closest first, quoted and comma-separated.
        valid: String,
    },
    /// [`UrdfOptions::locked`] names no joint of the robot.
    #[error(
        "`{source_name}`: robot.lock names joint `{joint}`, which is not a joint of this robot; valid movable joints (closest first): {valid}"
    )]
    UnknownLockedJoint {
        /// The file name.
        source_name: String,
        /// The joint asked for.
        joint: String,
        /// The movable joint names, closest first, quoted and comma-separated.
        valid: String,
    },
    /// A joint cannot be locked at the value asked (a fixed or mimic joint, a value outside
    /// its limits, a non-finite value).
    #[error("`{source_name}`: cannot lock joint `{joint}` at {value}: {why}")]
    BadLock {
        /// The file name.
        source_name: String,
        /// The joint.
        joint: String,
        /// The value asked for (or computed, for a mimic joint).
        value: f64,
        /// Why not, and what to do instead.
        why: String,
    },
    /// A number in the URDF is malformed, missing, of the wrong count or not finite.
    #[error(
        "`{source_name}`: {element} = \"{value}\": {why}; write finite decimal numbers (e.g. 0.5, -1e-3)"
    )]
    BadNumber {
        /// The file name.
        source_name: String,
        /// The element and attribute, e.g. `joint "panda_joint3" <origin rpy>`.
        element: String,
        /// The attribute's text (shortened past 80 characters).
        value: String,
        /// What is wrong with it.
        why: String,
    },
    /// The URDF file (or text) is larger than [`MAX_URDF_BYTES`].
    #[error(
        "`{path}` is {bytes} bytes or more, over the URDF size limit of {limit} bytes (MAX_URDF_BYTES, 32 MiB); a URDF this large is not a robot description (meshes belong in separate files)"
    )]
    TooLarge {
        /// The path (or source name).
        path: String,
        /// Its size as far as known, bytes.
        bytes: u64,
        /// [`MAX_URDF_BYTES`].
        limit: u64,
    },
    /// The path is not a regular file (a directory, FIFO, device or socket).
    #[error("`{path}` is a {kind}, not a regular file; give the path of a .urdf file")]
    NotRegularFile {
        /// The path as given.
        path: String,
        /// What it is.
        kind: &'static str,
    },
    /// More `<link>` or `<joint>` elements than [`MAX_URDF_LINKS`] / [`MAX_URDF_JOINTS`].
    #[error(
        "`{source_name}` has {count} <{element}> elements, over the limit of {limit}; a manipulator description needs far fewer (remove unused {element}s or split the file)"
    )]
    TooManyElements {
        /// The file name.
        source_name: String,
        /// `"link"` or `"joint"`.
        element: &'static str,
        /// How many the file has.
        count: usize,
        /// The limit.
        limit: usize,
    },
    /// The chain has more degrees of freedom than [`MAX_DOF`].
    #[error(
        "`{source_name}`: the chain to `{tip}` has {dof} moving joints, over the limit of {limit} (MAX_DOF); choose an earlier tip (robot.tip) or lock joints (robot.lock)"
    )]
    TooManyDof {
        /// The file name.
        source_name: String,
        /// The chain's tip link.
        tip: String,
        /// Its degrees of freedom.
        dof: usize,
        /// [`MAX_DOF`].
        limit: usize,
    },
    /// A moving body without mass: neither the link moved by the joint nor any link fixed or
    /// locked to it has an `<inertial>` with a positive mass.
    #[error(
        "`{source_name}`: link `{link}` is moved by a joint but neither it nor any link fixed (or locked) to it has mass; give it an <inertial> with a positive mass and inertia tensor"
    )]
    MissingInertial {
        /// The file name.
        source_name: String,
        /// The link.
        link: String,
    },
    /// A zero, negative or non-finite mass.
    #[error(
        "`{source_name}`: link `{link}` has mass {mass}; masses must be finite and > 0 (omit <inertial> only on massless links fixed to another link)"
    )]
    BadMass {
        /// The file name.
        source_name: String,
        /// The link.
        link: String,
        /// The mass.
        mass: f64,
    },
    /// A physically impossible inertia tensor.
    #[error(
        "`{source_name}`: link `{link}`: {why}; fix the <inertia> values (about the centre of mass, in the <inertial> origin's frame)"
    )]
    BadInertia {
        /// The file name.
        source_name: String,
        /// The link.
        link: String,
        /// What is wrong with it.
        why: String,
    },
    /// A zero or non-finite joint axis.
    #[error(
        "`{source_name}`: joint `{joint}` has axis {axis:?}; give it a non-zero finite <axis xyz=\"...\">"
    )]
    BadAxis {
        /// The file name.
        source_name: String,
        /// The joint.
        joint: String,
        /// The axis as given.
        axis: [f64; 3],
    },
    /// The chain has no degree of freedom.
    #[error(
        "`{source_name}` has no moving joint on the chain; a model needs at least one revolute, continuous or prismatic joint between the root and the tip (robot.tip) that is not locked (robot.lock) and not a mimic joint"
    )]
    NoMovingJoints {
        /// The file name.
        source_name: String,
    },
    /// [`Model::builtin`] with a name it does not know.
    #[error("unknown built-in robot `{name}`; valid names are: {valid}")]
    UnknownBuiltin {
        /// The name asked for.
        name: String,
        /// The valid names, comma-separated.
        valid: String,
    },
    /// [`Model::with_mass_scale`] with a link the model does not have (or that cannot move).
    #[error("model `{model}` has no movable link `{link}`; valid links are: {valid}")]
    UnknownLinkName {
        /// The model's name.
        model: String,
        /// The link asked for.
        link: String,
        /// The valid link names, comma-separated.
        valid: String,
    },
    /// A setting the model kind cannot represent.
    #[error("{what}: {why}")]
    Unsupported {
        /// What was asked.
        what: String,
        /// Why it cannot be done, and what to do instead.
        why: &'static str,
    },
}

/// The type of a moving joint.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum JointKind {
    /// Rotation about an axis, with position limits.
    Revolute,
    /// Rotation about an axis, unlimited.
    Continuous,
    /// Translation along an axis.
    Prismatic,
}

/// A moving joint's description: names, type, limits and the URDF `<dynamics>` values.
///
/// `damping` (viscous, N m s/rad or N s/m) and `friction` (Coulomb, N m or N) are stored as
/// given but are NOT part of the dynamics computed here (`tau = M qdd + C qd + G`): a plant that
/// wants them adds `-damping * qd` (and friction) to its torque itself.
#[derive(Debug, Clone, PartialEq)]
pub struct JointInfo {
    /// URDF joint name.
    pub name: String,
    /// Joint type.
    pub kind: JointKind,
    /// The link the joint hangs from.
    pub parent_link: String,
    /// The link it moves.
    pub child_link: String,
    /// Lower position limit (rad or m); `-inf` if continuous or not given.
    pub lower: f64,
    /// Upper position limit (rad or m); `+inf` if continuous or not given.
    pub upper: f64,
    /// Velocity limit (rad/s or m/s) as given (0 if not given before URDF 1.2, `inf` after).
    pub velocity: f64,
    /// Effort limit (N m or N) as given (0 if not given before URDF 1.2, `inf` after).
    pub effort: f64,
    /// Viscous damping coefficient from `<dynamics damping>` (0 if absent).
    pub damping: f64,
    /// Coulomb friction from `<dynamics friction>` (0 if absent).
    pub friction: f64,
}

impl JointInfo {
    fn unlimited(name: &str, parent: &str, child: &str) -> JointInfo {
        JointInfo {
            name: name.to_string(),
            kind: JointKind::Continuous,
            parent_link: parent.to_string(),
            child_link: child.to_string(),
            lower: f64::NEG_INFINITY,
            upper: f64::INFINITY,
            velocity: f64::INFINITY,
            effort: f64::INFINITY,
            damping: 0.0,
            friction: 0.0,
        }
    }
}

/// The closed set of robot descriptions.
#[derive(Debug, Clone, PartialEq)]
enum Kind {
    TwoLink(TwoLinkParams),
    Chain(Box<Chain>),
}

/// An immutable robot description. Build one, then allocate a [`Data`] with
/// [`Model::new_data`] and call the algorithms with both.
#[derive(Debug, Clone, PartialEq)]
pub struct Model {
    kind: Kind,
    name: String,
    joints: Vec<JointInfo>,
    tip: Option<String>,
    locked: Vec<(String, f64)>,
    mimics: Vec<String>,
}

/// The workspace of a [`Model`]: outputs of the algorithms and scratch space, allocated once.
#[derive(Debug, Clone)]
pub struct Data {
    n: usize,
    /// `M(q)`, row-major `n x n`, written by [`Model::compute_mass_matrix`].
    pub mass: Vec<f64>,
    /// `C(q, qd)`, row-major `n x n`, written by [`Model::compute_coriolis`].
    pub coriolis: Vec<f64>,
    /// `G(q)`, length `n`, written by [`Model::compute_gravity`].
    pub gravity: Vec<f64>,
    /// `C(q, qd) qd + G(q)`, length `n`, written by [`Model::compute_nle`].
    pub nle: Vec<f64>,
    /// `qdd`, length `n`, written by [`Model::forward_dynamics`], [`aba`] and
    /// [`crba_forward_dynamics`].
    pub qdd: Vec<f64>,
    /// `tau = M qdd + C qd + G`, length `n`, written by [`rnea`].
    pub tau: Vec<f64>,
    /// Cholesky factor scratch, `n x n`.
    factor: Vec<f64>,
    /// Vector scratch, length `n`.
    scratch: Vec<f64>,
    /// Per-body scratch of the chain algorithms (empty for the closed-form arm).
    chain: ChainData,
}

impl Data {
    /// Number of joints this workspace was sized for.
    pub fn dof(&self) -> usize {
        self.n
    }
}

fn check_positive(name: &'static str, value: f64) -> Result<(), ModelError> {
    if value > 0.0 && value.is_finite() {
        Ok(())
    } else {
        Err(ModelError::BadParameter {
            name,
            value,
            why: "must be finite and > 0",
        })
    }
}

/// The robot files shipped in `robots/`, by built-in name.
const ROBOT_FILES: [(&str, &str, &str); 4] = [
    (
        "two_link_urdf",
        "robots/two_link.urdf",
        include_str!("../../../robots/two_link.urdf"),
    ),
    (
        "planar3",
        "robots/planar3.urdf",
        include_str!("../../../robots/planar3.urdf"),
    ),
    (
        "ur5",
        "robots/ur5.urdf",
        include_str!("../../../robots/ur5.urdf"),
    ),
    (
        "panda",
        "robots/panda.urdf",
        include_str!("../../../robots/panda.urdf"),
    ),
];

/// Names accepted by [`Model::builtin`]: `"two_link"` (the closed form), then the URDF robots
/// shipped in `robots/` (compiled into the library): `"two_link_urdf"` (the same arm as a URDF
/// chain), `"planar3"`, `"ur5"` (UR5-kind 6-DOF), `"panda"` (Panda-kind 7-DOF).
pub fn builtin_names() -> [&'static str; 5] {
    [
        "two_link",
        ROBOT_FILES[0].0,
        ROBOT_FILES[1].0,
        ROBOT_FILES[2].0,
        ROBOT_FILES[3].0,
    ]
}

impl Model {
    /// The paper's planar two-link arm (SPEC section 6) with the given parameters.
    /// Masses, lengths and inertias must be finite and positive; `g` finite.
    pub fn two_link(p: TwoLinkParams) -> Result<Model, ModelError> {
        check_positive("m1", p.m1)?;
        check_positive("m2", p.m2)?;
        check_positive("l1", p.l1)?;
        check_positive("l2", p.l2)?;
        check_positive("i1", p.i1)?;
        check_positive("i2", p.i2)?;
        if !p.g.is_finite() {
            return Err(ModelError::BadParameter {
                name: "g",
                value: p.g,
                why: "must be finite",
            });
        }
        Ok(Model {
            kind: Kind::TwoLink(p),
            name: "two_link".to_string(),
            joints: vec![
                JointInfo::unlimited("joint1", "base", "link1"),
                JointInfo::unlimited("joint2", "link1", "link2"),
            ],
            tip: None,
            locked: Vec::new(),
            mimics: Vec::new(),
        })
    }

    /// A serial chain from URDF text with the default [`UrdfOptions`] (no tip: the tree's
    /// movable joints must form one chain); `source_name` (e.g. the file name) is used in error
    /// messages. Revolute, continuous, prismatic and fixed joints; links attached by fixed
    /// joints are merged into the moving body they hang from (centre of mass and inertia
    /// composed with the parallel-axis theorem). The root link is the world frame (a fixed
    /// base) and its inertial, like those of links fixed to it, does not enter the dynamics.
    /// Gravity is `(0, 0, -9.81)` in the root frame; change it with [`Model::with_gravity`].
    ///
    /// Errors ([`ModelError`]): a text over [`MAX_URDF_BYTES`], more than [`MAX_URDF_LINKS`]
    /// links or [`MAX_URDF_JOINTS`] joints, a chain over [`MAX_DOF`]; malformed XML (naming
    /// `source_name`); a malformed or non-finite number (naming the element); a tree that
    /// branches into several moving chains (listing the candidate tips); mimic joints that
    /// follow a degree of freedom; floating, planar and spherical joints (naming the joint); a
    /// moving body without mass, a non-positive mass, a tensor that is not positive
    /// semi-definite or violates the triangle inequality (naming the link); a zero axis; no
    /// moving joint.
    pub fn from_urdf_str(text: &str, source_name: &str) -> Result<Model, ModelError> {
        Model::from_urdf_str_with(text, source_name, &UrdfOptions::default())
    }

    /// [`Model::from_urdf_str`] with a chosen tip and locked joints (see [`UrdfOptions`]). An
    /// unknown tip or locked joint is an error listing the valid names, closest first.
    pub fn from_urdf_str_with(
        text: &str,
        source_name: &str,
        options: &UrdfOptions,
    ) -> Result<Model, ModelError> {
        let l = chain::urdf::load(text, source_name, options)?;
        Ok(Model {
            kind: Kind::Chain(Box::new(l.chain)),
            name: l.name,
            joints: l.joints,
            tip: Some(l.tip),
            locked: l.locked,
            mimics: l.mimics,
        })
    }

    /// [`Model::from_urdf_str`] on the contents of the file at `path` (named in errors).
    pub fn from_urdf_file(path: impl AsRef<std::path::Path>) -> Result<Model, ModelError> {
        Model::from_urdf_file_with(path, &UrdfOptions::default())
    }

    /// [`Model::from_urdf_str_with`] on the contents of the file at `path` (named in errors).
    /// The path must be a regular file (not a directory, FIFO or device: checked before it is
    /// opened, so that a FIFO cannot block) of at most [`MAX_URDF_BYTES`] (checked before
    /// reading; at most that plus one byte is read, so a file growing meanwhile is refused
    /// too). Invalid UTF-8 is an [`ModelError::Io`] error.
    pub fn from_urdf_file_with(
        path: impl AsRef<std::path::Path>,
        options: &UrdfOptions,
    ) -> Result<Model, ModelError> {
        let path = path.as_ref();
        let shown = path.display().to_string();
        let text = read_bounded(path, &shown)?;
        Model::from_urdf_str_with(&text, &shown, options)
    }

    /// A built-in robot by name (see [`builtin_names`]): `"two_link"` is
    /// `Model::two_link(TwoLinkParams::PAPER)`; the others are the URDF files of `robots/`.
    /// An unknown name is an error listing the valid ones.
    pub fn builtin(name: &str) -> Result<Model, ModelError> {
        Model::builtin_with(name, &UrdfOptions::default())
    }

    /// [`Model::builtin`] with loading options (a tip, locked joints) for the URDF robots; the
    /// closed-form `two_link` takes only the default options.
    pub fn builtin_with(name: &str, options: &UrdfOptions) -> Result<Model, ModelError> {
        if name == "two_link" {
            if *options != UrdfOptions::default() {
                return Err(ModelError::Unsupported {
                    what: "a tip or locked joints for `two_link`".to_string(),
                    why: "the closed-form arm has no URDF tree; use `two_link_urdf` to lock a joint",
                });
            }
            return Model::two_link(TwoLinkParams::PAPER);
        }
        match ROBOT_FILES.iter().find(|(n, _, _)| *n == name) {
            Some((_, file, text)) => Model::from_urdf_str_with(text, file, options),
            None => Err(ModelError::UnknownBuiltin {
                name: name.to_string(),
                valid: builtin_names().join(", "),
            }),
        }
    }

    /// This model with gravitational acceleration `g` (m/s^2, world/root-frame coordinates;
    /// the default for URDF chains is `(0, 0, -9.81)`). The closed-form two-link arm acts in a
    /// vertical plane with gravity along `-y`, so it accepts only `(0, -g, 0)` (any `g`, 0 turns
    /// gravity off) and gives [`ModelError::Unsupported`] otherwise.
    pub fn with_gravity(mut self, g: [f64; 3]) -> Result<Model, ModelError> {
        if let Some(bad) = g.iter().find(|x| !x.is_finite()) {
            return Err(ModelError::BadParameter {
                name: "gravity",
                value: *bad,
                why: "must be finite",
            });
        }
        match &mut self.kind {
            Kind::TwoLink(p) => {
                if g[0] != 0.0 || g[2] != 0.0 {
                    return Err(ModelError::Unsupported {
                        what: format!("gravity {g:?} for the closed-form two-link arm"),
                        why: "its plane is vertical with gravity along -y: use (0, -g, 0), or load robots/two_link.urdf for any direction",
                    });
                }
                p.g = -g[1];
            }
            Kind::Chain(c) => c.gravity = Vector3::new(g[0], g[1], g[2]),
        }
        Ok(self)
    }

    /// The gravitational acceleration `g` in world coordinates (m/s^2).
    pub fn gravity_vector(&self) -> [f64; 3] {
        match &self.kind {
            Kind::TwoLink(p) => [0.0, -p.g, 0.0],
            Kind::Chain(c) => [c.gravity.x, c.gravity.y, c.gravity.z],
        }
    }

    /// This model with the mass and rotational inertia of link `link` multiplied by `factor`
    /// (centre of mass unchanged), e.g. to model a payload mismatch between a plant and a
    /// controller's nominal model. For URDF chains `link` is any URDF link that moves (a
    /// moving joint's child, or a link fixed to one); only that link's own inertial is scaled.
    /// For the closed-form arm the links are `"link1"` and `"link2"` (`m_i` and `I_i` scale).
    /// Repeated calls compound. `factor` must be finite and > 0.
    pub fn with_mass_scale(mut self, link: &str, factor: f64) -> Result<Model, ModelError> {
        check_positive("mass scale factor", factor)?;
        let valid = self.movable_link_names();
        let unknown = |model: &Model| ModelError::UnknownLinkName {
            model: model.name.clone(),
            link: link.to_string(),
            valid: valid.join(", "),
        };
        match &mut self.kind {
            Kind::TwoLink(p) => match link {
                "link1" => (p.m1, p.i1) = (p.m1 * factor, p.i1 * factor),
                "link2" => (p.m2, p.i2) = (p.m2 * factor, p.i2 * factor),
                _ => return Err(unknown(&self)),
            },
            Kind::Chain(c) => {
                let Some(part) = c
                    .links
                    .iter_mut()
                    .find(|l| l.name == link && l.body.is_some())
                else {
                    return Err(unknown(&self));
                };
                part.scale *= factor;
                c.rebuild_inertias();
            }
        }
        Ok(self)
    }

    /// This model with the whole of body `body` (the `body`-th moving joint's child link and
    /// every link fixed to it) scaled in mass and rotational inertia by `factor`.
    /// `body < dof()`, `factor` finite and > 0; repeated calls compound.
    pub fn with_body_mass_scale(mut self, body: usize, factor: f64) -> Result<Model, ModelError> {
        check_positive("mass scale factor", factor)?;
        if body >= self.dof() {
            return Err(ModelError::BadParameter {
                name: "body index",
                value: body as f64,
                why: "must be < dof() (bodies are numbered from the base, 0-based)",
            });
        }
        match &mut self.kind {
            Kind::TwoLink(p) => {
                if body == 0 {
                    (p.m1, p.i1) = (p.m1 * factor, p.i1 * factor);
                } else {
                    (p.m2, p.i2) = (p.m2 * factor, p.i2 * factor);
                }
            }
            Kind::Chain(c) => {
                for l in c.links.iter_mut().filter(|l| l.body == Some(body)) {
                    l.scale *= factor;
                }
                c.rebuild_inertias();
            }
        }
        Ok(self)
    }

    /// The names of the links whose mass enters the dynamics (accepted by
    /// [`Model::with_mass_scale`]), in URDF file order.
    pub fn movable_link_names(&self) -> Vec<String> {
        match &self.kind {
            Kind::TwoLink(_) => vec!["link1".to_string(), "link2".to_string()],
            Kind::Chain(c) => c
                .links
                .iter()
                .filter(|l| l.body.is_some())
                .map(|l| l.name.clone())
                .collect(),
        }
    }

    /// The mass of body `i` (a moving link with everything fixed to it), kg. Panics if
    /// `i >= dof()`.
    pub fn body_mass(&self, i: usize) -> f64 {
        match &self.kind {
            Kind::TwoLink(p) => [p.m1, p.m2][i],
            Kind::Chain(c) => c.bodies[i].inertia.m,
        }
    }

    /// The robot's name (`"two_link"` for the built-in arm, the URDF `<robot name>` otherwise).
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Number of joints `n`.
    pub fn dof(&self) -> usize {
        match &self.kind {
            Kind::TwoLink(_) => 2,
            Kind::Chain(c) => c.bodies.len(),
        }
    }

    /// The two-link parameters, if this is the closed-form two-link arm.
    pub fn two_link_params(&self) -> Option<&TwoLinkParams> {
        match &self.kind {
            Kind::TwoLink(p) => Some(p),
            Kind::Chain(_) => None,
        }
    }

    /// The chain's tip link (the URDF link it ends at), `None` for the closed-form arm.
    pub fn tip_link(&self) -> Option<&str> {
        self.tip.as_deref()
    }

    /// The locked joints of a URDF chain and the values they are held at (rad or m), in URDF
    /// file order: every movable joint that is not a degree of freedom (see [`UrdfOptions`]).
    pub fn locked_joints(&self) -> &[(String, f64)] {
        &self.locked
    }

    /// The locked joints whose value follows a master through `<mimic>`: the options that
    /// reproduce this model lock every other locked joint and none of these.
    pub fn mimic_joints(&self) -> &[String] {
        &self.mimics
    }

    /// The moving joints, from the base outwards (index `i` is joint `i` of `q`).
    pub fn joints(&self) -> &[JointInfo] {
        &self.joints
    }

    /// `(lower, upper)` position limits per joint (`(-inf, inf)` where there is none).
    pub fn joint_limits(&self) -> Vec<(f64, f64)> {
        self.joints.iter().map(|j| (j.lower, j.upper)).collect()
    }

    /// Viscous damping coefficient per joint, from URDF `<dynamics>` (0 where absent). Not
    /// included in any algorithm here: see [`JointInfo`].
    pub fn damping(&self) -> Vec<f64> {
        self.joints.iter().map(|j| j.damping).collect()
    }

    /// Coulomb friction per joint, from URDF `<dynamics>` (0 where absent). Not included in any
    /// algorithm here: see [`JointInfo`].
    pub fn friction(&self) -> Vec<f64> {
        self.joints.iter().map(|j| j.friction).collect()
    }

    /// Allocates a workspace sized for this model.
    pub fn new_data(&self) -> Data {
        let n = self.dof();
        let chain = match &self.kind {
            Kind::TwoLink(_) => ChainData::default(),
            Kind::Chain(_) => ChainData::new(n),
        };
        Data {
            n,
            mass: vec![0.0; n * n],
            coriolis: vec![0.0; n * n],
            gravity: vec![0.0; n],
            nle: vec![0.0; n],
            qdd: vec![0.0; n],
            tau: vec![0.0; n],
            factor: vec![0.0; n * n],
            scratch: vec![0.0; n],
            chain,
        }
    }

    /// Writes `M(q)` into `data.mass` (CRBA for chains; see `src/chain/crba.rs`).
    pub fn compute_mass_matrix(&self, data: &mut Data, q: &[f64]) {
        match &self.kind {
            Kind::TwoLink(p) => {
                let m = p.mass([q[0], q[1]]);
                data.mass
                    .copy_from_slice(&[m[0][0], m[0][1], m[1][0], m[1][1]]);
            }
            Kind::Chain(c) => chain::crba::crba(c, &mut data.chain, q, &mut data.mass),
        }
    }

    /// Writes `C(q, qd)` into `data.coriolis`, the matrix for which `Mdot - 2C` is
    /// skew-symmetric (standard inertia convention): the Christoffel-symbol matrix
    /// `C_ij = sum_k (dM_ij/dq_k + dM_ik/dq_j - dM_jk/dq_i) qd_k / 2`, for chains the one of
    /// Pinocchio's `computeCoriolisMatrix` (see `src/chain/coriolis.rs`).
    pub fn compute_coriolis(&self, data: &mut Data, q: &[f64], qd: &[f64]) {
        match &self.kind {
            Kind::TwoLink(p) => {
                let c = p.coriolis([q[0], q[1]], [qd[0], qd[1]]);
                data.coriolis
                    .copy_from_slice(&[c[0][0], c[0][1], c[1][0], c[1][1]]);
            }
            Kind::Chain(c) => {
                chain::coriolis::coriolis(c, &mut data.chain, q, qd, &mut data.coriolis)
            }
        }
    }

    /// Writes `G(q)` (`= rnea(q, 0, 0)`) into `data.gravity`.
    pub fn compute_gravity(&self, data: &mut Data, q: &[f64]) {
        match &self.kind {
            Kind::TwoLink(p) => data.gravity.copy_from_slice(&p.gravity([q[0], q[1]])),
            Kind::Chain(c) => chain::gravity::gravity(c, &mut data.chain, q, &mut data.gravity),
        }
    }

    /// Writes `C(q, qd) qd + G(q)` (`= rnea(q, qd, 0)`) into `data.nle`.
    pub fn compute_nle(&self, data: &mut Data, q: &[f64], qd: &[f64]) {
        match &self.kind {
            Kind::TwoLink(p) => data
                .nle
                .copy_from_slice(&p.nle([q[0], q[1]], [qd[0], qd[1]])),
            Kind::Chain(c) => chain::rnea::rnea(c, &mut data.chain, q, qd, None, &mut data.nle),
        }
    }

    /// Forward dynamics `qdd = M(q)^-1 (tau - C(q, qd) qd - G(q))`, written into `data.qdd` and
    /// returned; no other field of `data` is changed. For chains this is [`aba`] (measured
    /// faster than [`crba_forward_dynamics`] at 2 to 7 joints, see the crate README). A
    /// singular `M` (impossible for a validated model) yields NaN, which the caller's
    /// finiteness check reports.
    pub fn forward_dynamics<'d>(
        &self,
        data: &'d mut Data,
        q: &[f64],
        qd: &[f64],
        tau: &[f64],
    ) -> &'d [f64] {
        aba(self, data, q, qd, tau)
    }

    /// `out = M(q) v`. For chains in O(n) without forming `M`: inverse dynamics at zero
    /// velocity and zero gravity with acceleration `v` (`M(q) v = rnea(q, 0, v)` with `g = 0`,
    /// see `src/chain/rnea.rs`); `data.mass` is not changed. For the closed-form arm, the
    /// closed-form `M(q)` times `v`, and `M(q)` is left in `data.mass`.
    pub fn mass_times(&self, data: &mut Data, q: &[f64], v: &[f64], out: &mut [f64]) {
        match &self.kind {
            Kind::TwoLink(_) => {
                self.compute_mass_matrix(data, q);
                linalg::mat_vec(&data.mass, v, out);
            }
            Kind::Chain(c) => chain::rnea::mass_times(c, &mut data.chain, q, v, out),
        }
    }

    /// The smallest pivot `d_j` of the Cholesky factorisation `M(q) = L diag(d) L^T` (each
    /// `d_j` the Schur complement of the leading block: all are > 0 iff `M(q)` is positive
    /// definite), or the first pivot that is not positive and finite, where the factorisation
    /// stops. Leaves `M(q)` in `data.mass`. Allocation-free.
    pub fn mass_matrix_min_pivot(&self, data: &mut Data, q: &[f64]) -> f64 {
        let n = self.dof();
        self.compute_mass_matrix(data, q);
        data.factor.copy_from_slice(&data.mass);
        linalg::cholesky_min_pivot(&mut data.factor, n)
    }

    /// Whether `M(q)` is numerically positive definite: every Cholesky pivot exceeds
    /// [`MASS_MATRIX_PD_REL_TOL`] times the largest diagonal entry of `M(q)`. A model whose
    /// `M(q)` is not (e.g. a last body that is a point mass on its joint axis, or whose every
    /// inertia is zero about it) is not a physical plant: forward dynamics would divide by
    /// zero. Leaves `M(q)` in `data.mass`. Allocation-free.
    pub fn is_mass_matrix_positive_definite(&self, data: &mut Data, q: &[f64]) -> bool {
        let pivot = self.mass_matrix_min_pivot(data, q);
        let n = self.dof();
        let scale = (0..n).map(|i| data.mass[i * n + i]).fold(0.0, f64::max);
        pivot.is_finite() && scale.is_finite() && pivot > MASS_MATRIX_PD_REL_TOL * scale
    }

    /// `out = M(q)^-1 v` by Cholesky; also leaves `M(q)` in `data.mass`. Writes NaN if `M(q)` is
    /// not numerically positive definite.
    pub fn mass_solve(&self, data: &mut Data, q: &[f64], v: &[f64], out: &mut [f64]) {
        let n = self.dof();
        self.compute_mass_matrix(data, q);
        data.factor.copy_from_slice(&data.mass);
        out.copy_from_slice(v);
        if linalg::cholesky_in_place(&mut data.factor, n) {
            linalg::cholesky_solve(&data.factor, n, out);
        } else {
            out.fill(f64::NAN);
        }
    }

    /// Kinetic energy `(1/2) qd^T M(q) qd`; leaves `M(q)` in `data.mass`.
    pub fn kinetic_energy(&self, data: &mut Data, q: &[f64], qd: &[f64]) -> f64 {
        self.compute_mass_matrix(data, q);
        let n = self.dof();
        let mut scratch = std::mem::take(&mut data.scratch);
        linalg::mat_vec(&data.mass, qd, &mut scratch[..n]);
        let e = 0.5 * scratch.iter().zip(qd).map(|(a, b)| a * b).sum::<f64>();
        data.scratch = scratch;
        e
    }

    /// Potential energy `V(q)` with `G(q) = dV/dq`: for chains `V = -g . sum_i m_i c_i(q)`
    /// (`c_i` the world centre of mass of body `i`). Allocation-free.
    pub fn potential_energy(&self, q: &[f64]) -> f64 {
        match &self.kind {
            Kind::TwoLink(p) => p.potential_energy([q[0], q[1]]),
            Kind::Chain(c) => chain::kinematics::potential_energy(c, q),
        }
    }
}

/// Reads a URDF file for [`Model::from_urdf_file_with`]: a regular file of at most
/// [`MAX_URDF_BYTES`], checked on the path before opening (a FIFO would block `open`) and on
/// the open handle (in case the path was replaced), read through `take(MAX_URDF_BYTES + 1)`.
fn read_bounded(path: &std::path::Path, shown: &str) -> Result<String, ModelError> {
    use std::io::Read;
    let io = |e: std::io::Error| ModelError::Io {
        path: shown.to_string(),
        message: e.to_string(),
    };
    let check = |meta: &std::fs::Metadata| -> Result<(), ModelError> {
        if !meta.is_file() {
            return Err(ModelError::NotRegularFile {
                path: shown.to_string(),
                kind: file_kind(&meta.file_type()),
            });
        }
        if meta.len() > MAX_URDF_BYTES {
            return Err(ModelError::TooLarge {
                path: shown.to_string(),
                bytes: meta.len(),
                limit: MAX_URDF_BYTES,
            });
        }
        Ok(())
    };
    check(&std::fs::metadata(path).map_err(io)?)?;
    let file = std::fs::File::open(path).map_err(io)?;
    check(&file.metadata().map_err(io)?)?;
    let mut text = String::new();
    file.take(MAX_URDF_BYTES + 1)
        .read_to_string(&mut text)
        .map_err(io)?;
    if text.len() as u64 > MAX_URDF_BYTES {
        return Err(ModelError::TooLarge {
            path: shown.to_string(),
            bytes: text.len() as u64,
            limit: MAX_URDF_BYTES,
        });
    }
    Ok(text)
}

/// What a non-regular file is, for [`ModelError::NotRegularFile`].
fn file_kind(t: &std::fs::FileType) -> &'static str {
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        if t.is_fifo() {
            return "FIFO (named pipe)";
        }
        if t.is_char_device() {
            return "character device";
        }
        if t.is_block_device() {
            return "block device";
        }
        if t.is_socket() {
            return "socket";
        }
    }
    if t.is_dir() {
        "directory"
    } else {
        "special file"
    }
}

/// Inverse dynamics by the recursive Newton-Euler algorithm:
/// `tau = M(q) qdd + C(q, qd) qd + G(q)`, written into `data.tau` and returned (all slices of
/// length `n`). For the closed-form arm it is `M qdd + nle` from the closed form; for chains
/// the recursion in `src/chain/rnea.rs`. No other field of `data` is changed.
pub fn rnea<'d>(
    model: &Model,
    data: &'d mut Data,
    q: &[f64],
    qd: &[f64],
    qdd: &[f64],
) -> &'d [f64] {
    match &model.kind {
        Kind::TwoLink(p) => {
            let m = p.mass([q[0], q[1]]);
            let h = p.nle([q[0], q[1]], [qd[0], qd[1]]);
            data.tau[0] = m[0][0] * qdd[0] + m[0][1] * qdd[1] + h[0];
            data.tau[1] = m[1][0] * qdd[0] + m[1][1] * qdd[1] + h[1];
        }
        Kind::Chain(c) => chain::rnea::rnea(c, &mut data.chain, q, qd, Some(qdd), &mut data.tau),
    }
    &data.tau
}

/// The first two entries of a slice as an array (NaN where the slice is shorter), without
/// bounds-check panics on the closed-form path.
#[inline(always)]
fn two(x: &[f64]) -> [f64; 2] {
    match x {
        [a, b, ..] => [*a, *b],
        _ => [f64::NAN; 2],
    }
}

/// Forward dynamics by the articulated body algorithm, `qdd = M^-1 (tau - C qd - G)` in O(n),
/// written into `data.qdd` and returned (see `src/chain/aba.rs`). For the closed-form arm, the
/// closed-form 2x2 solve. This is what [`Model::forward_dynamics`] calls.
pub fn aba<'d>(model: &Model, data: &'d mut Data, q: &[f64], qd: &[f64], tau: &[f64]) -> &'d [f64] {
    match &model.kind {
        Kind::TwoLink(p) => {
            let (q, qd, tau) = (two(q), two(qd), two(tau));
            let a = p.forward_dynamics(q, qd, tau).unwrap_or([f64::NAN; 2]);
            if let [a0, a1, ..] = data.qdd.as_mut_slice() {
                (*a0, *a1) = (a[0], a[1]);
            }
        }
        Kind::Chain(c) => chain::aba::aba(c, &mut data.chain, q, qd, tau, &mut data.qdd),
    }
    &data.qdd
}

/// Forward dynamics by CRBA + Cholesky: solves `M(q) qdd = tau - rnea(q, qd, 0)`, written into
/// `data.qdd` and returned; `M` is factored in private scratch, so `data.mass` is unchanged.
/// The independent oracle for [`aba`] (see `src/chain/crba_fd.rs`). NaN if `M` is not
/// numerically positive definite.
pub fn crba_forward_dynamics<'d>(
    model: &Model,
    data: &'d mut Data,
    q: &[f64],
    qd: &[f64],
    tau: &[f64],
) -> &'d [f64] {
    let n = model.dof();
    match &model.kind {
        Kind::TwoLink(p) => {
            let m = p.mass([q[0], q[1]]);
            let h = p.nle([q[0], q[1]], [qd[0], qd[1]]);
            data.factor
                .copy_from_slice(&[m[0][0], m[0][1], m[1][0], m[1][1]]);
            data.qdd[0] = tau[0] - h[0];
            data.qdd[1] = tau[1] - h[1];
            if linalg::cholesky_in_place(&mut data.factor, n) {
                linalg::cholesky_solve(&data.factor, n, &mut data.qdd);
            } else {
                data.qdd.fill(f64::NAN);
            }
        }
        Kind::Chain(c) => chain::crba_fd::crba_forward_dynamics(
            c,
            &mut data.chain,
            q,
            qd,
            tau,
            &mut data.factor,
            &mut data.qdd,
        ),
    }
    &data.qdd
}

#[cfg(test)]
mod tests;
