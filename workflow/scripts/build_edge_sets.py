import logging

from kimono_pipeline.library.edge_sets import run

logging.basicConfig(filename=snakemake.log[0], level=logging.INFO)
fig = run(
    snakemake.params.template_dir,
    snakemake.input.parts,
    snakemake.output.npz,
    snakemake.output.figures,
    parts=dict(snakemake.params.parts),
)
logging.info("edge sets per part %s", fig["parts"])
