import logging

from kimono_pipeline.library.build import run

logging.basicConfig(filename=snakemake.log[0], level=logging.INFO)
scans = [dict(r) for r in snakemake.params.scans]
ids = [r["id"] for r in scans]
fig = run(
    scans,
    snakemake.params.base_scan,
    dict(zip(ids, snakemake.input.plys, strict=True)),
    dict(zip(ids, snakemake.input.measures, strict=True)),
    snakemake.params.template_dir,
    snakemake.input.parts,
    snakemake.input.edge_sets,
    snakemake.output.npz.rsplit("/", 1)[0],
    sizing=dict(snakemake.params.sizing),
)
logging.info("library: base %s, %d targets", fig["base"], len(fig["targets"]))
