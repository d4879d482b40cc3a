//! MJCF and URDF loading on small fixtures: conventions and error messages.

use std::path::{Path, PathBuf};

use dexlfd_robot::mjcf::{load_mjcf, MjcfConversion};
use dexlfd_robot::{urdf, Kinematics, Shape};
use nalgebra::Vector3;

fn conv(root: &str) -> MjcfConversion {
    MjcfConversion {
        robot_name: "t".into(),
        root_body: root.into(),
        strip_prefix: "r:".into(),
        joint_names: vec![],
        mimics: vec![],
        site_links: vec![("r:tip".into(), "tip".into())],
        site_link_mass_kg: 1e-4,
    }
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

fn tip_position(path: &Path, q: &[f64]) -> Vector3<f64> {
    let m = load_mjcf(path, &conv("r:base")).unwrap().model;
    let kin = Kinematics::new(&m);
    kin.forward(q).unwrap()[kin.link_id("tip").unwrap()]
        .translation
        .vector
}

#[test]
fn angles_default_to_degrees_and_joint_pos_offsets_the_axis() {
    let dir = tempfile::tempdir().unwrap();
    // A hinge about z placed 0.1 m along x; the tip sits 0.2 m along x.
    let p = write(
        dir.path(),
        "a.xml",
        r#"<mujoco><worldbody><body name="r:base">
             <body name="r:arm" euler="0 0 90">
               <joint name="r:j" type="hinge" pos="0.1 0 0" axis="0 0 1" range="-90 90"/>
               <site name="r:tip" pos="0.2 0 0"/>
             </body></body></worldbody></mujoco>"#,
    );
    let m = load_mjcf(&p, &conv("r:base")).unwrap().model;
    let j = &m.joints[m.joint_id("j").unwrap()];
    let lim = j.limits.unwrap();
    assert!(
        (lim.upper - std::f64::consts::FRAC_PI_2).abs() < 1e-12,
        "range in degrees"
    );
    // Body rotated 90 deg about z: the tip is at (0, 0.2, 0) at q = 0.
    let t0 = tip_position(&p, &[0.0]);
    assert!((t0 - Vector3::new(0.0, 0.2, 0.0)).norm() < 1e-12, "{t0}");
    // Rotating the hinge by +90 deg about its own point (0, 0.1, 0) sends the tip to (-0.1, 0.1, 0).
    let t1 = tip_position(&p, &[std::f64::consts::FRAC_PI_2]);
    assert!((t1 - Vector3::new(-0.1, 0.1, 0.0)).norm() < 1e-12, "{t1}");
}

#[test]
fn radians_quaternions_w_first_and_default_classes() {
    let dir = tempfile::tempdir().unwrap();
    let p = write(
        dir.path(),
        "b.xml",
        r#"<mujoco>
             <compiler angle="radian"/>
             <default>
               <default class="arm"><joint axis="0 1 0" range="-1 1" damping="0.3"/>
                 <default class="soft"><joint damping="0.7"/></default>
               </default>
             </default>
             <worldbody><body name="r:base" childclass="arm">
               <body name="r:a" quat="0 0 0 1"><joint name="r:ja"/>
                 <body name="r:b" pos="0 0 1"><joint name="r:jb" class="soft"/>
                   <site name="r:tip" pos="0 0 1"/>
                 </body></body></body></worldbody></mujoco>"#,
    );
    let m = load_mjcf(&p, &conv("r:base")).unwrap().model;
    let ja = &m.joints[m.joint_id("ja").unwrap()];
    let jb = &m.joints[m.joint_id("jb").unwrap()];
    assert_eq!(ja.limits.unwrap().upper, 1.0, "radian ranges unchanged");
    assert_eq!(ja.dynamics.damping, 0.3, "childclass default");
    assert_eq!(
        jb.dynamics.damping, 0.7,
        "class overrides, inherits the rest"
    );
    assert_eq!(
        jb.axis.into_inner(),
        Vector3::y(),
        "inherited from the parent class"
    );
    // quat (w x y z) = (0 0 0 1) is a half turn about z: z stays z.
    let t = tip_position(&p, &[0.0, 0.0]);
    assert!((t - Vector3::new(0.0, 0.0, 2.0)).norm() < 1e-12);
}

#[test]
fn includes_meshes_and_fromto_capsules() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::create_dir(dir.path().join("meshes")).unwrap();
    write(dir.path(), "meshes/m.stl", "solid x\nendsolid x\n");
    write(
        dir.path(),
        "parts.xml",
        r#"<mujoco><asset><mesh name="m" file="m.stl" scale="0.001 0.001 0.001"/></asset></mujoco>"#,
    );
    let p = write(
        dir.path(),
        "c.xml",
        r#"<mujoco><compiler meshdir="meshes"/><include file="parts.xml"/>
             <worldbody><body name="r:base">
               <geom type="mesh" mesh="m" contype="0" conaffinity="0"/>
               <geom type="capsule" fromto="0 0 0 0 0.2 0" size="0.01" group="3"/>
             </body></worldbody></mujoco>"#,
    );
    let m = load_mjcf(&p, &conv("r:base")).unwrap();
    assert_eq!(m.source_files.len(), 2);
    assert_eq!(m.mesh_files, vec![dir.path().join("meshes").join("m.stl")]);
    let base = &m.model.links[0];
    assert_eq!(base.visuals.len(), 1, "group 3 is not visual");
    assert_eq!(
        base.collisions.len(),
        1,
        "contype=conaffinity=0 is not collision"
    );
    match &base.collisions[0].shape {
        Shape::Capsule { radius_m, length_m } => {
            assert_eq!(*radius_m, 0.01);
            assert!((length_m - 0.2).abs() < 1e-12);
        }
        s => panic!("{s:?}"),
    }
    let axis = base.collisions[0].link_from_shape.rotation * Vector3::z();
    assert!((axis - Vector3::y()).norm() < 1e-12);
}

fn mjcf_error(text: &str) -> String {
    let dir = tempfile::tempdir().unwrap();
    let p = write(dir.path(), "bad.xml", text);
    let e = load_mjcf(&p, &conv("r:base")).unwrap_err().to_string();
    assert!(e.contains("bad.xml"), "the error names the file: {e}");
    e
}

#[test]
fn bad_mjcf_names_the_file_element_and_line() {
    let e = mjcf_error("<mujoco><worldbody><body name=\"r:base\">");
    assert!(e.contains("not well-formed XML"), "{e}");
    let e = mjcf_error(
        "<mujoco><worldbody>\n<body name=\"r:base\">\n<body name=\"r:x\"><joint name=\"r:j\" range=\"a b\"/></body></body></worldbody></mujoco>",
    );
    assert!(
        e.contains(":3: <joint>") && e.contains("'a' is not a number"),
        "{e}"
    );
    let e = mjcf_error(
        "<mujoco><worldbody><body name=\"r:base\"><geom class=\"nope\"/></body></worldbody></mujoco>",
    );
    assert!(e.contains("unknown default class 'nope'"), "{e}");
    let e = mjcf_error(
        "<mujoco><worldbody><body name=\"r:base\"><geom type=\"mesh\" mesh=\"m\"/></body></worldbody></mujoco>",
    );
    assert!(e.contains("no <mesh name=\"m\"> asset"), "{e}");
    let e = mjcf_error(
        "<mujoco><worldbody><body name=\"r:base\"><body name=\"r:x\"><joint name=\"a\"/><joint name=\"b\"/></body></body></worldbody></mujoco>",
    );
    assert!(e.contains("has 2 joints"), "{e}");
    let e = mjcf_error("<mujoco><worldbody><body name=\"other\"/></worldbody></mujoco>");
    assert!(e.contains("no <body name=\"r:base\">"), "{e}");
    let e = mjcf_error("<mujoco><include file=\"missing.xml\"/></mujoco>");
    assert!(
        e.contains("missing.xml") && e.contains("does not exist"),
        "{e}"
    );
    let e = mjcf_error("<robot/>");
    assert!(e.contains("must be <mujoco>"), "{e}");
}

#[test]
fn missing_model_file_names_it() {
    let e = load_mjcf(Path::new("/nonexistent/hand.xml"), &conv("r:base"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("/nonexistent/hand.xml"), "{e}");
    let e = urdf::load_urdf(Path::new("/nonexistent/hand.urdf"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("/nonexistent/hand.urdf"), "{e}");
}

fn urdf_error(text: &str) -> String {
    let e = urdf::parse_urdf(text, Path::new("bad.urdf"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("bad.urdf"), "{e}");
    e
}

#[test]
fn bad_urdf_names_the_file_and_element() {
    let e = urdf_error("<robot name=\"r\"><link name=\"a\"/><link name=\"b\"/></robot>");
    assert!(
        e.contains("exactly one root link") && e.contains("a, b"),
        "{e}"
    );
    let e = urdf_error(
        "<robot name=\"r\"><link name=\"a\"/><joint name=\"j\" type=\"revolute\"><parent link=\"a\"/><child link=\"c\"/></joint></robot>",
    );
    assert!(
        e.contains("<child>") && e.contains("no link named 'c'"),
        "{e}"
    );
    let e = urdf_error(
        "<robot name=\"r\"><link name=\"a\"/><link name=\"b\"/><joint name=\"j\" type=\"planar\"><parent link=\"a\"/><child link=\"b\"/></joint></robot>",
    );
    assert!(e.contains("type 'planar' is not supported"), "{e}");
    let e = urdf_error(
        "<robot name=\"r\"><link name=\"a\"/><link name=\"b\"/><joint name=\"j\" type=\"revolute\"><parent link=\"a\"/><child link=\"b\"/></joint></robot>",
    );
    assert!(e.contains("needs <limit>"), "{e}");
    let e = urdf_error(
        "<robot name=\"r\"><link name=\"a\"/><link name=\"b\"/><joint name=\"j\" type=\"revolute\"><parent link=\"a\"/><child link=\"b\"/><limit lower=\"1\" upper=\"0\"/></joint></robot>",
    );
    assert!(e.contains("not an ordered finite range"), "{e}");
    let e = urdf_error("<robot name=\"r\"><link name=\"a\"><visual><geometry><box size=\"1 x 1\"/></geometry></visual></link></robot>");
    assert!(
        e.contains("<box>") && e.contains("'x' is not a number"),
        "{e}"
    );
}

#[test]
fn a_floating_joint_is_read_as_fixed_at_its_origin() {
    // The scene models of the Gymnasium-Robotics tasks hang moving bodies from `world` this way.
    let model = urdf::parse_urdf(
        "<robot name=\"scene\"><link name=\"world\"/><link name=\"object\"/><joint name=\"object_pose\" type=\"floating\"><parent link=\"world\"/><child link=\"object\"/><origin xyz=\"1 2 3\" rpy=\"0 0 0\"/></joint></robot>",
        Path::new("scene.urdf"),
    )
    .unwrap();
    let kin = Kinematics::new(&model);
    assert_eq!(kin.dof_count(), 0, "no degrees of freedom");
    let poses = kin.forward(&[]).unwrap();
    let object = kin.link_id("object").unwrap();
    assert_eq!(
        poses[object].translation.vector,
        Vector3::new(1.0, 2.0, 3.0)
    );
}
