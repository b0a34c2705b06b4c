import logging

from kimono_pipeline.library.build import run_measure

logging.basicConfig(filename=snakemake.log[0], level=logging.INFO)
fig = run_measure(
    snakemake.wildcards.scan,
    dict(snakemake.params.row),
    snakemake.input.ply,
    snakemake.input.figures,
    snakemake.params.template_dir,
    snakemake.input.edge_sets,
    snakemake.output[0],
    accept=dict(snakemake.params.accept),
)
logging.info("dimensions (cm) %s", fig["dimensions"])
