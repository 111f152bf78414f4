<?xml version="1.0" encoding="UTF-8"?>
<mime-info xmlns="http://www.freedesktop.org/standards/shared-mime-info">
  <mime-type type="application/x-waterway-project">
    <comment>Waterway Inspector project</comment>
    <comment xml:lang="zh_CN">航道巡检工程</comment>
    <sub-class-of type="application/json"/>
    <icon name="waterway-inspector"/>
    <glob pattern="*.wwi"/>
  </mime-type>
</mime-info>
