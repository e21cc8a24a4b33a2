#define QC_INSTANTIATION_TOKEN "{gain-test}"
