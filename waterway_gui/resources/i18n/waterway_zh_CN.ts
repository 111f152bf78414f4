<?xml version='1.0' encoding='utf-8'?>
<TS version="2.1" language="zh_CN">
<context>
    <name>ChangePane</name>
    <message>
        <location filename="../../gui/panes.py" line="223" />
        <source>before</source>
        <translation>前期</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="223" />
        <source>swipe</source>
        <translation>卷帘</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="224" />
        <source>after</source>
        <translation>后期</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="224" />
        <source>difference</source>
        <translation>差值</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="234" />
        <source>Auto (Otsu)</source>
        <translation>自动（Otsu）</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="244" />
        <source>Apply weights</source>
        <translation>应用权重</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="253" />
        <source>id</source>
        <translation>编号</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="253" />
        <source>area m²</source>
        <translation>面积 m²</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="253" />
        <source>E</source>
        <translation>东坐标</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="253" />
        <source>N</source>
        <translation>北坐标</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="254" />
        <source>mean D</source>
        <translation>平均 D</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="260" />
        <source>View</source>
        <translation>视图</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="265" />
        <source>Threshold D</source>
        <translation>阈值 D</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="266" />
        <source>Band weights</source>
        <translation>波段权重</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="267" />
        <source>Changed area</source>
        <translation>变化面积</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="268" />
        <source>Regions</source>
        <translation>变化区域</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="269" />
        <source>Legend</source>
        <translation>图例</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="322" />
        <source>{0:,.1f} m² ({1:.2f} % of the common coverage)</source>
        <translation>{0:,.1f} m²（占共同覆盖区的 {1:.2f} %）</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="332" />
        <source>D above the threshold, light yellow to deep red:</source>
        <translation>高于阈值的 D，由浅黄到深红：</translation>
    </message>
</context>
<context>
    <name>FlightPathPane</name>
    <message>
        <location filename="../../gui/panes.py" line="95" />
        <source>Easting (m)</source>
        <translation>东坐标 (m)</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="96" />
        <source>Northing (m)</source>
        <translation>北坐标 (m)</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="99" />
        <source>before</source>
        <translation>前期</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="100" />
        <source>after</source>
        <translation>后期</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="104" />
        <source>Epoch</source>
        <translation>时相</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="123" />
        <source>raw POS</source>
        <translation>原始 POS</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="130" />
        <source>refined POS</source>
        <translation>优化后 POS</translation>
    </message>
</context>
<context>
    <name>LayersPane</name>
    <message>
        <location filename="../../gui/panes.py" line="30" />
        <location filename="../../gui/panes.py" line="78" />
        <source>Change map</source>
        <translation>变化图</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="30" />
        <location filename="../../gui/panes.py" line="78" />
        <source>Footprints</source>
        <translation>像片覆盖范围</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="30" />
        <location filename="../../gui/panes.py" line="78" />
        <source>DOMs (before/after)</source>
        <translation>正射影像（前/后）</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="39" />
        <source>Up</source>
        <translation>上移</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="39" />
        <source>Down</source>
        <translation>下移</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="43" />
        <source>Opacity</source>
        <translation>不透明度</translation>
    </message>
</context>
<context>
    <name>MainWindow</name>
    <message>
        <location filename="../../gui/main_window.py" line="78" />
        <source>Waterway Inspector</source>
        <translation>航道巡检 Waterway Inspector</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="95" />
        <source>Layers</source>
        <translation>图层</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="96" />
        <source>Flight path</source>
        <translation>航线</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="97" />
        <source>Change</source>
        <translation>变化</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="98" />
        <source>EKF residuals</source>
        <translation>EKF 残差</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="99" />
        <source>Log</source>
        <translation>日志</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="137" />
        <source>E — N —</source>
        <translation>东 — 北 —</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="139" />
        <source>GSD —</source>
        <translation>地面分辨率 —</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="160" />
        <source>&amp;File</source>
        <translation>文件(&amp;F)</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="161" />
        <source>&amp;New project</source>
        <translation>新建项目(&amp;N)</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="162" />
        <source>&amp;Open project…</source>
        <translation>打开项目(&amp;O)…</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="163" />
        <source>&amp;Save project</source>
        <translation>保存项目(&amp;S)</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="165" />
        <source>Add &amp;before survey…</source>
        <translation>添加前期航测(&amp;B)…</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="166" />
        <source>Add &amp;after survey…</source>
        <translation>添加后期航测(&amp;A)…</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="167" />
        <source>Open &amp;run folder…</source>
        <translation>打开运行目录(&amp;R)…</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="169" />
        <source>Export PDF &amp;report…</source>
        <translation>导出 PDF 报告(&amp;R)…</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="170" />
        <source>Export change &amp;polygons / GeoTIFF…</source>
        <translation>导出变化多边形 / GeoTIFF(&amp;P)…</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="171" />
        <source>Recent projects</source>
        <translation>最近的项目</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="174" />
        <source>&amp;Quit</source>
        <translation>退出(&amp;Q)</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="175" />
        <source>&amp;Process</source>
        <translation>处理(&amp;P)</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="176" />
        <source>&amp;Refine POS</source>
        <translation>优化 POS(&amp;R)</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="177" />
        <source>Build &amp;DOMs</source>
        <translation>生成正射影像(&amp;D)</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="178" />
        <source>Detect &amp;changes</source>
        <translation>变化检测(&amp;C)</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="179" />
        <source>Run &amp;all</source>
        <translation>全部运行(&amp;A)</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="180" />
        <source>&amp;Cancel</source>
        <translation>取消(&amp;C)</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="181" />
        <source>&amp;View</source>
        <translation>视图(&amp;V)</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="184" />
        <source>&amp;Help</source>
        <translation>帮助(&amp;H)</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="185" />
        <source>&amp;About</source>
        <translation>关于(&amp;A)</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="186" />
        <source>&amp;Keyboard shortcuts</source>
        <translation>快捷键(&amp;K)</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="187" />
        <source>Main</source>
        <translation>主工具栏</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="209" />
        <source>Open project</source>
        <translation>打开项目</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="209" />
        <location filename="../../gui/main_window.py" line="237" />
        <source>Projects (*.wwi)</source>
        <translation>项目文件 (*.wwi)</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="214" />
        <source>Open run folder</source>
        <translation>打开运行目录</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="236" />
        <source>Save project</source>
        <translation>保存项目</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="246" />
        <source>cannot save the project: {0}</source>
        <translation>无法保存项目：{0}</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="260" />
        <source>Image folder of the {0} survey</source>
        <translation>{0}航测的影像目录</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="272" />
        <source>A task is already running.</source>
        <translation>已有任务在运行。</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="285" />
        <source>{0}: done</source>
        <translation>{0}：完成</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="293" />
        <source>{0}: failed</source>
        <translation>{0}：失败</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="299" />
        <source>{0}: cancelled</source>
        <translation>{0}：已取消</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="318" />
        <source>Add the before and the after survey first (File menu).</source>
        <translation>请先添加前期和后期航测（文件菜单）。</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="345" />
        <source>GSD {0:.3f} m</source>
        <translation>地面分辨率 {0:.3f} m</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="468" />
        <source>E {0:,.1f}  N {1:,.1f}</source>
        <translation>东 {0:,.1f}  北 {1:,.1f}</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="478" />
        <location filename="../../gui/main_window.py" line="499" />
        <source>Open a run with a change map first.</source>
        <translation>请先打开含有变化图的运行目录。</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="480" />
        <source>Export change polygons and rasters to</source>
        <translation>导出变化多边形和栅格到</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="501" />
        <source>Export PDF report</source>
        <translation>导出 PDF 报告</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="515" />
        <source>&lt;b&gt;Waterway Inspector {0}&lt;/b&gt;&lt;br&gt;EKF POS refinement, orthophoto mosaics and multi-band difference change detection for low-overlap UAV river surveys.</source>
        <translation>&lt;b&gt;航道巡检 {0}&lt;/b&gt;&lt;br&gt;基于扩展卡尔曼滤波的 POS 优化、正射影像拼接与多波段差分变化检测，适用于低重叠度无人机河道航测。</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="520" />
        <source>F5 refine POS · F6 build DOMs · F7 detect changes · F9 run all · Esc cancel&lt;br&gt;Ctrl+O open · Ctrl+S save · Ctrl+P PDF report · Ctrl+E export changes&lt;br&gt;Swipe view: drag the divider, ← / → nudge it (Shift: ten times further)</source>
        <translation>F5 优化 POS · F6 生成正射影像 · F7 变化检测 · F9 全部运行 · Esc 取消&lt;br&gt;Ctrl+O 打开 · Ctrl+S 保存 · Ctrl+P PDF 报告 · Ctrl+E 导出变化&lt;br&gt;卷帘视图：拖动分隔线，← / → 微调（Shift：十倍步长）</translation>
    </message>
</context>
<context>
    <name>MapView</name>
    <message>
        <location filename="../../gui/mapview.py" line="48" />
        <source>Easting (m)</source>
        <translation>东坐标 (m)</translation>
    </message>
    <message>
        <location filename="../../gui/mapview.py" line="49" />
        <source>Northing (m)</source>
        <translation>北坐标 (m)</translation>
    </message>
</context>
<context>
    <name>ProgressWidget</name>
    <message>
        <location filename="../../gui/main_window.py" line="36" />
        <source>Ready</source>
        <translation>就绪</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="40" />
        <location filename="../../gui/main_window.py" line="57" />
        <location filename="../../gui/main_window.py" line="63" />
        <source>Cancel</source>
        <translation>取消</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="50" />
        <source>Cancelling…</source>
        <translation>正在取消…</translation>
    </message>
</context>
<context>
    <name>ResidualPane</name>
    <message>
        <location filename="../../gui/panes.py" line="156" />
        <source>innovation (px)</source>
        <translation>新息 (像素)</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="158" />
        <source>NIS / dof</source>
        <translation>NIS / 自由度</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="159" />
        <source>exposure</source>
        <translation>曝光点</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="161" />
        <source>Select an exposure in the flight path.</source>
        <translation>请在航线中选择一个曝光点。</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="201" />
        <source>{0} #{1} {2}: innovation {3:.2f} px, NIS {4:.2f} (bound {5:.2f}), ties {6:.0f} used / {7:.0f} rejected, correction dE {8:+.2f} m dN {9:+.2f} m dyaw {10:+.2f}°</source>
        <translation>{0} #{1} {2}：新息 {3:.2f} 像素，NIS {4:.2f}（界限 {5:.2f}），连接点 使用 {6:.0f} / 剔除 {7:.0f}，改正 dE {8:+.2f} m dN {9:+.2f} m d偏航 {10:+.2f}°</translation>
    </message>
</context>
</TS>