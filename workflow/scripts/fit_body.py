import logging

from kimono_pipeline.fit import run

logging.basicConfig(filename=snakemake.log[0], level=logging.INFO)
body = {k: v for k, v in dict(snakemake.params.body).items() if k != "name"}
fig = run(
    snakemake.input.library,
    body,
    snakemake.output.ply.rsplit("/", 1)[0],
    parts=dict(snakemake.params.parts),
    fit=dict(snakemake.params.fit),
    sizing=dict(snakemake.params.sizing),
)
logging.info(
    "relative error mean %.4f max %.4f (base mesh %.4f / %.4f), extrapolation %s, fit %.1f ms",
    fig["rel_error_mean"],
    fig["rel_error_max"],
    fig["base_rel_error_mean"],
    fig["base_rel_error_max"],
    fig["extrapolation"],
    fig["fit_ms"],
)
