//! Plays a few seconds of a match headless and writes what the camera sees then as a
//! PNG: `cargo run --release -p sim --example snapshot -- SECONDS OUT.png`.

use field::FieldConfig;
use field::camera::CameraModel;
use ipc_types::{RadioFrame, TeamColor};
use robot_model::RobotModel;
use sim::{Setup, SimConfig, Simulation};
use sim_camera::Renderer;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let seconds: f64 = args.next().map_or(Ok(5.0), |s| s.parse())?;
    let out = args.next().unwrap_or_else(|| "snapshot.png".into());
    let setup = Setup {
        field: FieldConfig::default().field(),
        robot: RobotModel::default(),
        our_color: TeamColor::Yellow,
        tick_s: 1.0 / 60.0,
        config: SimConfig::default(),
    };
    let mut simulation = Simulation::new(setup, 0);
    for _ in 0..(seconds * 60.0) as usize {
        simulation.step(None::<&RadioFrame>);
    }
    let camera = &CameraModel::layout(&simulation.setup().field, 1, 1280, 1024, 4.0)[0];
    let renderer = Renderer::new(
        &simulation.setup().field,
        camera,
        &simulation.setup().robot,
        &patterns::PatternTable::paper(),
        &simulation.setup().config.camera,
    )?;
    let mut frame = bytemuck::zeroed_box::<ipc_types::CameraFrame>();
    renderer.render(&simulation.scene(), 0, &mut frame);
    let (width, height) = (frame.width, frame.height);
    let bytes = &frame.pixels[..(width * height * 3) as usize];
    let file = std::io::BufWriter::new(std::fs::File::create(&out)?);
    let mut encoder = png::Encoder::new(file, width, height);
    encoder.set_color(png::ColorType::Rgb);
    encoder.write_header()?.write_image_data(bytes)?;
    println!("wrote {out}");
    Ok(())
}
