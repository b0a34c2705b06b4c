import logging

from kimono_pipeline.scan.register import run

logging.basicConfig(filename=snakemake.log[0], level=logging.INFO)
fig = run(
    snakemake.params.scan_dir,
    snakemake.params.template_dir,
    snakemake.output.ply,
    snakemake.output.figures,
    ply=snakemake.input.ply,
    **dict(snakemake.params.settings),
)
logging.info("fitness %.3f rmse %.3f cm yaw %.1f deg", fig["fitness"], fig["inlier_rmse_cm"], fig["yaw_deg"])
