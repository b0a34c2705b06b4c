import logging

from kimono_pipeline.texture.render import run

logging.basicConfig(filename=snakemake.log[0], level=logging.INFO)
names = run(
    snakemake.input.ply,
    snakemake.input.uv,
    snakemake.input.library,
    snakemake.output[0],
    px_per_cm=snakemake.params.px_per_cm,
    patterns=list(snakemake.params.patterns),
    corrected_ply=snakemake.input.corrected,
)
logging.info("wrote %s", names)
