import logging

from kimono_pipeline.tailoring.sizing import run

logging.basicConfig(filename=snakemake.log[0], level=logging.INFO)
logging.info(
    "%s",
    run(
        snakemake.params.body,
        snakemake.output[0],
        **dict(snakemake.params.sizing),
    ),
)
