import logging

from kimono_pipeline.sizing import run

logging.basicConfig(filename=snakemake.log[0], level=logging.INFO)
logging.info(
    "%s",
    run(
        snakemake.params.body,
        snakemake.output[0],
        bolt_width=snakemake.params.bolt_width,
        formulas=dict(snakemake.params.formulas),
    ),
)
