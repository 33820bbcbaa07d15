//! URDF robot descriptions: the six-axis serial chain read out of one (`trical model
//! import`, `Robot.from_urdf`), and a model written as one (`trical model export`,
//! `Robot.to_urdf`).
//!
//! Reading finds the chain from the root link (or a given base link) to the tip (`tool0`
//! where there is one), folds fixed joints into their neighbours, leaves joints off that
//! chain (the passive, mimic levers of a parallelogram arm) out, and refuses a chain that
//! is not exactly six independent revolute joints, naming what it found. The geometry
//! conversion is core's [`SerialChain::to_model`] (exact). Units: URDF's metres and
//! radians become the model's millimetres and degrees.

use std::collections::HashMap;
use std::fmt::Write as _;
use std::path::Path;

use nalgebra::Vector3;
use trical_core::frame::{rot_x, rot_y, rot_z};
use trical_core::identifiable::{IdentifiableOptions, MeasurementKind, identifiable_parameters};
use trical_core::serial_chain::{ChainJoint, SerialChain, urdf_joint_origins};
use trical_core::{Frame, RobotModel};

use crate::files::{IoError, read_text};

/// Which chain to take out of a description, and what to call the model.
#[derive(Debug, Clone, Default)]
pub struct ImportOptions {
    /// The link the chain starts at (default: the description's root link).
    pub base: Option<String>,
    /// The link it ends at (default: `tool0` where present, else the end of the longest
    /// chain of actuated joints).
    pub tip: Option<String>,
    /// The model's name (default: the description's robot name).
    pub name: Option<String>,
}

/// A model read from a description, with what the reader had to decide or could not find.
#[derive(Debug, Clone)]
pub struct Imported {
    /// The model (exact geometry, limits, masses where the description gives them).
    pub model: RobotModel,
    /// The chain's base link.
    pub base: String,
    /// Its tip link.
    pub tip: String,
    /// The six actuated joints, base first.
    pub joints: Vec<String>,
    /// Warnings for the user (missing inertials, ignored joints, continuous joints).
    pub notes: Vec<String>,
}

impl Imported {
    /// The model TOML of an import: a header naming the source, the chain and the notes,
    /// then the model. `source` is what to call the description (its file name).
    pub fn to_toml_string(&self, source: &str) -> String {
        let mut s = format!(
            "# {}: imported by trical {} from {source}, the serial chain {} -> {}\n\
             # (joints {}). Exact: the model's rigid FK equals the description's.\n\
             # q_i is the URDF joint position; lengths mm, angles degrees.\n",
            self.model.name,
            env!("CARGO_PKG_VERSION"),
            self.base,
            self.tip,
            self.joints.join(", "),
        );
        for n in &self.notes {
            let _ = writeln!(s, "# NOTE: {n}");
        }
        s.push_str(&self.model.to_toml_string());
        s
    }
}

/// The largest length a description may give, m (as the model's 100 m).
const MAX_LENGTH_M: f64 = 100.0;

/// A joint of the description, as written.
#[derive(Debug, Clone)]
struct UrdfJoint {
    name: String,
    kind: String,
    parent: String,
    child: String,
    origin: Frame,
    axis: [f64; 3],
    limit: Option<[f64; 3]>, // lower, upper (rad), velocity (rad/s)
    mimic: Option<String>,
    line: u32,
}

/// A link's mass and centre of mass (in its own frame, mm), if it has an `<inertial>`.
#[derive(Debug, Clone, Copy)]
struct Inertial {
    mass_kg: f64,
    com_mm: Vector3<f64>,
}

/// The description's tree.
#[derive(Debug, Default)]
struct Tree {
    robot: String,
    links: HashMap<String, Option<Inertial>>,
    link_order: Vec<String>,
    joints: Vec<UrdfJoint>,
}

/// Read a description file and take its six-axis chain.
pub fn read_urdf(path: &Path, opts: &ImportOptions) -> Result<Imported, IoError> {
    let text = read_text(path)?;
    import_urdf_str(&text, opts).map_err(|message| IoError::Urdf {
        path: path.to_path_buf(),
        message,
    })
}

/// Take the six-axis chain of a description given as text; the error says what and where
/// (line numbers of the XML).
pub fn import_urdf_str(text: &str, opts: &ImportOptions) -> Result<Imported, String> {
    let tree = parse(text)?;
    let base = match &opts.base {
        Some(b) => known_link(&tree, b, "base")?,
        None => tree.root()?,
    };
    let tip = match &opts.tip {
        Some(t) => known_link(&tree, t, "tip")?,
        None => tree.default_tip(&base)?,
    };
    let path = tree.path(&base, &tip)?;
    let mut notes = Vec::new();
    let chain = tree.chain(&path, &mut notes)?;
    let joints: Vec<String> = chain.joints.iter().map(|j| j.name.clone()).collect();
    let mut model = chain.to_model().map_err(|e| e.to_string())?;
    if let Some(n) = &opts.name {
        model.name = n.clone();
    }
    model.validate().map_err(|e| e.to_string())?;
    tree.note_off_chain(&path, &mut notes);
    let model = with_computed_identify(model, &mut notes)?;
    Ok(Imported {
        model,
        base,
        tip,
        joints,
        notes,
    })
}

/// The model with its `[identify]` list computed for ball measurements
/// (`trical_core::identifiable`), for the tool frame as imported: a probe mounted later
/// changes what can be seen, so the note says to compute it again then.
fn with_computed_identify(
    model: RobotModel,
    notes: &mut Vec<String>,
) -> Result<RobotModel, String> {
    let set = identifiable_parameters(
        &model,
        MeasurementKind::Balls,
        &IdentifiableOptions::default(),
    )
    .map_err(|e| format!("computing the identifiable parameters: {e}"))?;
    notes.push(format!(
        "[identify] lists the {} parameters ball measurements can identify with the tool \
         frame as imported (the tip link); compute them again (model params) once the \
         probe's tool frame is set",
        set.kept.len()
    ));
    Ok(set.apply_to(&model))
}

fn known_link(tree: &Tree, name: &str, what: &str) -> Result<String, String> {
    if tree.links.contains_key(name) {
        Ok(name.to_string())
    } else {
        Err(format!(
            "the {what} link `{name}` is not in the description (links: {})",
            tree.link_order.join(", ")
        ))
    }
}

/// Parse the XML into links and joints, checking every number.
fn parse(text: &str) -> Result<Tree, String> {
    let doc = roxmltree::Document::parse(text).map_err(|e| format!("not well-formed XML: {e}"))?;
    let root = doc.root_element();
    if root.tag_name().name() != "robot" {
        return Err(format!(
            "the root element is <{}>, not <robot>: not a URDF",
            root.tag_name().name()
        ));
    }
    let mut tree = Tree {
        robot: root.attribute("name").unwrap_or("robot").to_string(),
        ..Tree::default()
    };
    for node in root.children().filter(|n| n.is_element()) {
        let line = doc.text_pos_at(node.range().start).row;
        match node.tag_name().name() {
            "link" => {
                let name = attr(&node, "name", line)?;
                let inertial = parse_inertial(&doc, &node)?;
                if tree.links.insert(name.clone(), inertial).is_some() {
                    return Err(format!("line {line}: link `{name}` is defined twice"));
                }
                tree.link_order.push(name);
            }
            "joint" => tree.joints.push(parse_joint(&doc, &node, line)?),
            _ => {}
        }
    }
    let mut children = HashMap::new();
    for j in &tree.joints {
        for l in [&j.parent, &j.child] {
            if !tree.links.contains_key(l) {
                return Err(format!(
                    "line {}: joint `{}` names link `{l}`, which is not defined",
                    j.line, j.name
                ));
            }
        }
        if let Some(other) = children.insert(j.child.clone(), j.name.clone()) {
            return Err(format!(
                "line {}: link `{}` is the child of both `{other}` and `{}`: not a tree",
                j.line, j.child, j.name
            ));
        }
    }
    Ok(tree)
}

fn attr(node: &roxmltree::Node<'_, '_>, name: &str, line: u32) -> Result<String, String> {
    node.attribute(name).map(str::to_string).ok_or_else(|| {
        format!(
            "line {line}: <{}> has no `{name}` attribute",
            node.tag_name().name()
        )
    })
}

fn child<'a, 'input>(
    node: &roxmltree::Node<'a, 'input>,
    tag: &str,
) -> Option<roxmltree::Node<'a, 'input>> {
    node.children()
        .find(|n| n.is_element() && n.tag_name().name() == tag)
}

/// Numbers of an attribute (`count` of them), finite and within `max`.
fn numbers(
    node: &roxmltree::Node<'_, '_>,
    name: &str,
    count: usize,
    max: f64,
    line: u32,
) -> Result<Vec<f64>, String> {
    let Some(v) = node.attribute(name) else {
        return Ok(vec![0.0; count]);
    };
    let where_ = || format!("line {line}: <{}> `{name}`", node.tag_name().name());
    let xs = v
        .split_whitespace()
        .map(|t| {
            t.parse::<f64>()
                .map_err(|_| format!("{}: `{t}` is not a number", where_()))
        })
        .collect::<Result<Vec<f64>, String>>()?;
    if xs.len() != count {
        return Err(format!(
            "{}: {count} numbers expected, found {}",
            where_(),
            xs.len()
        ));
    }
    if let Some(x) = xs.iter().find(|x| !x.is_finite() || x.abs() > max) {
        return Err(format!(
            "{}: {x} is not a finite number within ±{max}",
            where_()
        ));
    }
    Ok(xs)
}

/// An `<origin xyz rpy>` (m, rad; URDF's rpy is `Rz(y) Ry(p) Rx(r)`) as a frame in mm.
fn parse_origin(
    doc: &roxmltree::Document<'_>,
    parent: &roxmltree::Node<'_, '_>,
) -> Result<Frame, String> {
    let Some(o) = child(parent, "origin") else {
        return Ok(Frame::IDENTITY);
    };
    let line = doc.text_pos_at(o.range().start).row;
    let xyz = numbers(&o, "xyz", 3, MAX_LENGTH_M, line)?;
    let rpy = numbers(&o, "rpy", 3, 100.0, line)?;
    Ok(Frame::new(
        rot_z(rpy[2]) * rot_y(rpy[1]) * rot_x(rpy[0]),
        Vector3::new(xyz[0], xyz[1], xyz[2]) * 1000.0,
    ))
}

fn parse_inertial(
    doc: &roxmltree::Document<'_>,
    link: &roxmltree::Node<'_, '_>,
) -> Result<Option<Inertial>, String> {
    let Some(i) = child(link, "inertial") else {
        return Ok(None);
    };
    let line = doc.text_pos_at(i.range().start).row;
    let mass_kg = match child(&i, "mass") {
        Some(m) => numbers(&m, "value", 1, 1e5, line)?[0],
        None => return Err(format!("line {line}: <inertial> has no <mass>")),
    };
    if mass_kg < 0.0 {
        return Err(format!("line {line}: negative mass {mass_kg} kg"));
    }
    Ok(Some(Inertial {
        mass_kg,
        com_mm: parse_origin(doc, &i)?.p,
    }))
}

fn parse_joint(
    doc: &roxmltree::Document<'_>,
    node: &roxmltree::Node<'_, '_>,
    line: u32,
) -> Result<UrdfJoint, String> {
    let name = attr(node, "name", line)?;
    let kind = attr(node, "type", line)?;
    let link_of = |tag: &str| -> Result<String, String> {
        let n = child(node, tag)
            .ok_or_else(|| format!("line {line}: joint `{name}` has no <{tag}>"))?;
        attr(&n, "link", line)
    };
    let axis = match child(node, "axis") {
        Some(a) => {
            let v = numbers(&a, "xyz", 3, 1e3, line)?;
            [v[0], v[1], v[2]]
        }
        None => [1.0, 0.0, 0.0], // URDF's default
    };
    let limit = match child(node, "limit") {
        Some(l) => {
            let one = |k: &str| numbers(&l, k, 1, 1e4, line).map(|v| v[0]);
            Some([one("lower")?, one("upper")?, one("velocity")?])
        }
        None => None,
    };
    Ok(UrdfJoint {
        parent: link_of("parent")?,
        child: link_of("child")?,
        origin: parse_origin(doc, node)?,
        axis,
        limit,
        mimic: child(node, "mimic").map(|m| m.attribute("joint").unwrap_or("?").to_string()),
        name,
        kind,
        line,
    })
}

/// Whether a joint is an actuated axis of the arm (revolute, not mimicking another).
fn actuated(j: &UrdfJoint) -> bool {
    matches!(j.kind.as_str(), "revolute" | "continuous") && j.mimic.is_none()
}

impl Tree {
    fn parent_joint(&self, link: &str) -> Option<&UrdfJoint> {
        self.joints.iter().find(|j| j.child == link)
    }

    /// The one link that is no joint's child.
    fn root(&self) -> Result<String, String> {
        let roots: Vec<&String> = self
            .link_order
            .iter()
            .filter(|l| self.parent_joint(l).is_none())
            .collect();
        match roots.as_slice() {
            [r] => Ok((*r).clone()),
            [] => Err("the description has no root link (joints form a loop)".into()),
            rs => Err(format!(
                "the description has {} root links ({}): give the base link",
                rs.len(),
                rs.iter().map(|s| s.as_str()).collect::<Vec<_>>().join(", ")
            )),
        }
    }

    /// The joints from `base` down to `tip`, base first.
    fn path(&self, base: &str, tip: &str) -> Result<Vec<&UrdfJoint>, String> {
        let mut out = Vec::new();
        let mut at = tip;
        while at != base {
            match self.parent_joint(at) {
                Some(j) => {
                    out.push(j);
                    at = &j.parent;
                }
                None => {
                    return Err(format!(
                        "the tip link `{tip}` is not below the base link `{base}`"
                    ));
                }
            }
        }
        out.reverse();
        Ok(out)
    }

    /// `tool0` below the base, else the end of the longest chain of actuated joints.
    fn default_tip(&self, base: &str) -> Result<String, String> {
        if self.links.contains_key("tool0") && self.path(base, "tool0").is_ok() {
            return Ok("tool0".into());
        }
        let leaves: Vec<(&String, usize)> = self
            .link_order
            .iter()
            .filter(|l| !self.joints.iter().any(|j| &j.parent == *l))
            .filter_map(|l| {
                let p = self.path(base, l).ok()?;
                Some((l, p.iter().filter(|j| actuated(j)).count()))
            })
            .collect();
        let most = leaves.iter().map(|(_, n)| *n).max().unwrap_or(0);
        let best: Vec<&String> = leaves
            .iter()
            .filter(|(_, n)| *n == most)
            .map(|(l, _)| *l)
            .collect();
        match best.as_slice() {
            [l] => Ok((*l).clone()),
            _ => Err(format!(
                "several links end a chain of {most} actuated joints ({}): give the tip link",
                best.iter()
                    .map(|s| s.as_str())
                    .collect::<Vec<_>>()
                    .join(", ")
            )),
        }
    }

    /// The serial chain along `path`: fixed joints folded in, masses gathered per body.
    fn chain(&self, path: &[&UrdfJoint], notes: &mut Vec<String>) -> Result<SerialChain, String> {
        let mut joints = Vec::new();
        let mut acc = Frame::IDENTITY;
        for j in path {
            match j.kind.as_str() {
                "fixed" => acc = acc * j.origin,
                "revolute" | "continuous" => {
                    if let Some(m) = &j.mimic {
                        return Err(format!(
                            "line {}: joint `{}` on the chain mimics `{m}`: trical models six independent axes",
                            j.line, j.name
                        ));
                    }
                    joints.push(self.chain_joint(j, acc * j.origin, notes)?);
                    acc = Frame::IDENTITY;
                }
                other => {
                    return Err(format!(
                        "line {}: joint `{}` is {other}: trical models arms of six revolute joints",
                        j.line, j.name
                    ));
                }
            }
        }
        if joints.len() == 6 && joints.iter().all(|j| j.mass_kg == 0.0) {
            notes.push(
                "the description gives no <inertial> for the moving links: masses are 0, so \
                 the joint compliances cannot be identified until mass_kg/com_mm are given"
                    .into(),
            );
        }
        Ok(SerialChain {
            name: self.robot.clone(),
            joints,
            tip: acc,
        })
    }

    fn chain_joint(
        &self,
        j: &UrdfJoint,
        origin: Frame,
        notes: &mut Vec<String>,
    ) -> Result<ChainJoint, String> {
        let (limits_deg, speed) = match (j.kind.as_str(), j.limit) {
            (_, Some([lo, hi, v])) if j.kind == "revolute" => {
                ([lo.to_degrees(), hi.to_degrees()], v)
            }
            ("continuous", l) => {
                notes.push(format!(
                    "joint `{}` is continuous: its limits are set to ±360°",
                    j.name
                ));
                ([-360.0, 360.0], l.map_or(0.0, |l| l[2]))
            }
            _ => {
                return Err(format!(
                    "line {}: revolute joint `{}` has no <limit>",
                    j.line, j.name
                ));
            }
        };
        let (mass_kg, com) = self.body_mass(&j.child);
        Ok(ChainJoint {
            name: j.name.clone(),
            origin,
            axis: j.axis,
            limits_deg,
            max_speed_deg_s: (speed > 0.0).then(|| speed.to_degrees()),
            mass_kg,
            com_mm: [com[0], com[1], com[2]],
        })
    }

    /// The mass and centre of mass (in `link`'s frame, mm) of `link` and every link fixed
    /// to it.
    fn body_mass(&self, link: &str) -> (f64, Vector3<f64>) {
        let mut stack = vec![(link.to_string(), Frame::IDENTITY)];
        let (mut m, mut moment) = (0.0, Vector3::zeros());
        while let Some((l, f)) = stack.pop() {
            if let Some(Some(i)) = self.links.get(&l) {
                m += i.mass_kg;
                moment += f.transform_point(&i.com_mm) * i.mass_kg;
            }
            for j in self
                .joints
                .iter()
                .filter(|j| j.parent == l && j.kind == "fixed")
            {
                stack.push((j.child.clone(), f * j.origin));
            }
        }
        if m > 0.0 {
            (m, moment / m)
        } else {
            (0.0, Vector3::zeros())
        }
    }

    /// Notes for the joints below the chain's bodies that are not on it (mimic levers).
    fn note_off_chain(&self, path: &[&UrdfJoint], notes: &mut Vec<String>) {
        let on: Vec<&str> = path.iter().map(|j| j.name.as_str()).collect();
        for j in self
            .joints
            .iter()
            .filter(|j| j.kind != "fixed" && !on.contains(&j.name.as_str()))
        {
            let what = match &j.mimic {
                Some(m) => format!("passive, mimics `{m}`"),
                None => j.kind.clone(),
            };
            notes.push(format!(
                "joint `{}` ({what}) is not on the serial chain: it and the links it carries are left out",
                j.name
            ));
        }
    }
}

/// Whether [`model_to_urdf`] leaves something of `model` out: joint compliance, which URDF
/// cannot express (the file's header gives the values).
pub fn compliance_left_out(model: &RobotModel) -> bool {
    model.joints.iter().any(|j| j.compliance_deg_per_nm != 0.0)
}

/// Whether [`model_to_urdf`] leaves out identified transmission errors (`harmonics_deg`):
/// a URDF joint is `q` itself, so the file's FK is the model's without them (the header
/// gives the values).
pub fn harmonics_left_out(model: &RobotModel) -> bool {
    model.joints.iter().any(|j| j.harmonics_deg != [0.0; 4])
}

/// The header's line on transmission errors (empty for a model without them).
fn harmonics_note(model: &RobotModel) -> String {
    if !harmonics_left_out(model) {
        return String::new();
    }
    let per_joint: Vec<String> = model
        .joints
        .iter()
        .map(|j| format!("[{}]", j.harmonics_deg.map(|x| x.to_string()).join(", ")))
        .collect();
    format!(
        "\n     transmission errors harmonics_deg [sin q, cos q, sin 2q, cos 2q] of joints 1..6 =\n     {}\n     \
         (added to each joint angle; this file's FK is the model's without them).",
        per_joint.join(", ")
    )
}

/// The model as a URDF: root `world`, the base frame as a fixed joint to `base_link`
/// (frame 0), `link_1..link_6` (the MDH frames, so their inertials are the model's
/// masses and centres of mass), `flange` (frame 6) and `tcp` (the tool frame) as fixed
/// links. Exact: its FK (any URDF library) is the model's rigid FK. Compliance and the
/// payload have no URDF form: the header comment says so and gives them.
pub fn model_to_urdf(model: &RobotModel) -> String {
    let mut s = String::new();
    let c: Vec<String> = model
        .joints
        .iter()
        .map(|j| format!("{}", j.compliance_deg_per_nm))
        .collect();
    let _ = write!(
        s,
        "<?xml version=\"1.0\"?>\n<!-- Written by trical {} from the model \"{}\".\n     \
         The geometry is the model's MDH + beta rows as joint origins: forward kinematics of\n     \
         this file equals trical's rigid forward kinematics of the model.\n     \
         NOT IN THIS FILE (URDF has no form for them; the model TOML keeps them):\n     \
         joint compliances c1..c6 = [{}] deg/Nm (the deflection under gravity torque);\n     \
         the payload, {} kg at [{}] mm in the flange frame.{}\n     \
         Inertia tensors are unknown to trical and written as zero. -->\n",
        env!("CARGO_PKG_VERSION"),
        xml_escape(&model.name).replace("--", "- -"),
        c.join(", "),
        model.payload.mass_kg,
        model.payload.com_mm.map(|x| x.to_string()).join(", "),
        harmonics_note(model),
    );
    let _ = writeln!(s, "<robot name=\"{}\">", xml_escape(&model.name));
    let _ = writeln!(s, "  <link name=\"world\"/>\n  <link name=\"base_link\"/>");
    let base = model.base.frame();
    fixed_joint(&mut s, "world-base_link", "world", "base_link", &base);
    let origins = urdf_joint_origins(model);
    for (i, (j, o)) in model.joints.iter().zip(&origins).enumerate() {
        let (parent, link) = (link_name(i), link_name(i + 1));
        let _ = writeln!(s, "  <link name=\"{link}\">");
        if j.mass_kg > 0.0 {
            let c = j.com_mm.map(|x| x / 1000.0);
            let _ = writeln!(
                s,
                "    <inertial>\n      <origin xyz=\"{} {} {}\" rpy=\"0 0 0\"/>\n      <mass value=\"{}\"/>\n      \
                 <inertia ixx=\"0\" ixy=\"0\" ixz=\"0\" iyy=\"0\" iyz=\"0\" izz=\"0\"/>\n    </inertial>",
                c[0], c[1], c[2], j.mass_kg
            );
        }
        let _ = writeln!(s, "  </link>");
        let [lo, hi] = j.limits_deg;
        let v = j.max_speed_deg_s.unwrap_or(0.0).to_radians();
        let _ = writeln!(
            s,
            "  <joint name=\"joint_{n}\" type=\"revolute\">\n    <parent link=\"{parent}\"/>\n    \
             <child link=\"{link}\"/>\n    {}\n    <axis xyz=\"0 0 1\"/>\n    \
             <limit lower=\"{}\" upper=\"{}\" effort=\"0\" velocity=\"{v}\"/>\n  </joint>",
            origin_xml(&o.origin),
            lo.to_radians(),
            hi.to_radians(),
            n = i + 1,
        );
    }
    let _ = writeln!(s, "  <link name=\"flange\"/>\n  <link name=\"tcp\"/>");
    fixed_joint(
        &mut s,
        "link_6-flange",
        "link_6",
        "flange",
        &Frame::IDENTITY,
    );
    let tool = model.tool.frame();
    fixed_joint(&mut s, "flange-tcp", "flange", "tcp", &tool);
    s.push_str("</robot>\n");
    s
}

fn link_name(i: usize) -> String {
    if i == 0 {
        "base_link".into()
    } else {
        format!("link_{i}")
    }
}

fn fixed_joint(s: &mut String, name: &str, parent: &str, child: &str, f: &Frame) {
    let _ = writeln!(
        s,
        "  <joint name=\"{name}\" type=\"fixed\">\n    <parent link=\"{parent}\"/>\n    \
         <child link=\"{child}\"/>\n    {}\n  </joint>",
        origin_xml(f)
    );
}

/// `<origin xyz rpy>` of a frame (mm → m; URDF's rpy = the ZYX angles reversed).
fn origin_xml(f: &Frame) -> String {
    let zyx = f.zyx();
    format!(
        "<origin xyz=\"{} {} {}\" rpy=\"{} {} {}\"/>",
        f.p[0] / 1000.0,
        f.p[1] / 1000.0,
        f.p[2] / 1000.0,
        zyx[2],
        zyx[1],
        zyx[0]
    )
}

fn xml_escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
        .replace('\'', "&apos;")
}
