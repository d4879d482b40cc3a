//! Compiles the protobuf schemas (dexlfd.v1 and the Foxglove schemas the viewer channels use)
//! with protox (pure Rust, no protoc needed): Rust types through prost-build, and the
//! FileDescriptorSet bytes that go into each MCAP schema record.

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let files = [
        "proto/dexlfd/v1/step.proto",
        "proto/foxglove/FrameTransforms.proto",
        "proto/foxglove/PoseInFrame.proto",
        "proto/foxglove/PosesInFrame.proto",
        "proto/foxglove/Log.proto",
        "proto/foxglove/CompressedImage.proto",
    ];
    println!("cargo:rerun-if-changed=proto");
    let fds = protox::compile(files, ["proto"])?;
    let out = std::path::PathBuf::from(std::env::var("OUT_DIR")?);
    std::fs::write(
        out.join("descriptors.bin"),
        prost::Message::encode_to_vec(&fds),
    )?;
    prost_build::Config::new().compile_fds(fds)?;
    Ok(())
}
