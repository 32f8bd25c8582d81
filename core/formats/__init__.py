"""Readers and writers of the file formats traffic3d meets: KRTD cameras, our YAML cameras,
KPF annotations, ActEV JSON."""
