"""The configuration's keys and the checks that need no site: `schema` declares every key
(unit, range, meaning), `checks` converts and checks tables and the rules across keys,
`reference` writes the configuration reference from both. Loading a file, zone files and
zones' geometry included, is daemon.config's, above daemon.site."""
