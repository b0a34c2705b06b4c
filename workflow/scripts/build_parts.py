import logging

from kimono_pipeline.library.parts import run

logging.basicConfig(filename=snakemake.log[0], level=logging.INFO)
fig = run(
    snakemake.params.template_dir,
    snakemake.output.npz,
    snakemake.output.figures,
    parts=dict(snakemake.params.parts),
)
logging.info("faces per part %s", fig["faces_per_part"])
