use nerf::dataset::cars::ImagePipeline;
use nerf::fit::{FitConfig, TrainView, Trainer};
use nerf::image::Image;
fn main() {
    autodiff::set_threads(2);
    let args: Vec<String> = std::env::args().collect();
    let img = Image::load(std::path::Path::new(&args[1])).unwrap();
    let mut cfg = FitConfig::preset("fast").unwrap();
    cfg.random_background = args.get(2).map(|s| s == "1").unwrap_or(false);
    cfg.lr_init = args.get(3).and_then(|s| s.parse().ok()).unwrap_or(5e-3);
    cfg.steps = 400;
    cfg.open_far = args.get(4).map(|s| s == "1").unwrap_or(true);
    let cam = ImagePipeline::default().final_camera(0.0);
    let views = vec![TrainView::new(&cam, &img, None)];
    let mut tr = Trainer::new(cfg);
    for i in 0..400 {
        let s = tr.step(&views).unwrap();
        if i % 50 == 0 {
            println!("step {i} loss {:.5} psnr {:.2}", s.loss, s.psnr);
        }
    }
    let r = tr.model.render(&cam);
    println!(
        "render psnr {:.2} iou {:.3} mean alpha {:.3} truth alpha {:.3}",
        nerf::metrics::psnr(&r.image, &img),
        nerf::metrics::silhouette_iou(&r.image, &img),
        r.image.data.iter().map(|p| p[3]).sum::<f32>() / 1024.0,
        img.data.iter().map(|p| p[3]).sum::<f32>() / 1024.0
    );
}
