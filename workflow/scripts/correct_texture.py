import logging

from kimono_pipeline.texture.stage import run

logging.basicConfig(filename=snakemake.log[0], level=logging.INFO)
fig = run(
    snakemake.input.ply,
    snakemake.input.library,
    snakemake.params.template_dir,
    {k: v for k, v in dict(snakemake.params.body).items() if k != "name"},
    snakemake.output.obj.rsplit("/", 1)[0],
    texture=dict(snakemake.params.texture),
    sizing=dict(snakemake.params.sizing),
    parts=dict(snakemake.params.parts),
    fit=dict(snakemake.params.fit),
)
logging.info(
    "metrics %s; ms %s", {k: fig[k] for k in ("before", "global", "local", "cloth") if k in fig}, fig["ms"]
)
