<PlusConfiguration><VolumeReconstruction SkipInterval="1e300" /></PlusConfiguration>
