<PlusConfiguration><VolumeReconstruction OutputExtent="0 3e9 0 10 0 10" /></PlusConfiguration>
