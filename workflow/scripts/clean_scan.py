import logging

from kimono_pipeline.scan.clean import run

logging.basicConfig(filename=snakemake.log[0], level=logging.INFO)
fig = run(
    snakemake.params.scan_dir,
    snakemake.output.ply,
    snakemake.output.figures,
    **dict(snakemake.params.settings),
)
logging.info("%s", fig)
