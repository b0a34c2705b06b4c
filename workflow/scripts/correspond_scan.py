import logging

from kimono_pipeline.correspond.stage import run

logging.basicConfig(filename=snakemake.log[0], level=logging.INFO)
fig = run(
    snakemake.input.ply,
    snakemake.params.template_dir,
    snakemake.output.ply,
    snakemake.output.figures,
    body=dict(snakemake.params.body),
    sizing=dict(snakemake.params.sizing),
    **dict(snakemake.params.settings),
)
logging.info(
    "openings %s surface distance mean %.3f cm", fig["openings_used"], fig["surface_distance_cm"]["mean"]
)
